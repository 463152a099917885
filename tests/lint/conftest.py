"""Builders of compiled scenarios for the lint tests: sensible defaults, distinct spans."""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from types import MappingProxyType

import pytest

from atcctl.diagnostics import Diagnostic, Span
from atcctl.model.resolve import local_horizon_for, resolve_layer
from atcctl.model.scenario import (
    Aircraft,
    BiLevel,
    Controller,
    ForbiddenArea,
    LayerDef,
    Range,
    Role,
    Scenario,
    Setpoints,
    Settings,
    SingleLevel,
    Vec2,
    Weights,
)
from atcctl.units import DEG, NAUTICAL_MILE_M

PATH = "test.atc"
KM = 1000.0

Bound = float | tuple[float, float]


def _range(value: Bound, scale: float = 1.0) -> Range:
    if isinstance(value, tuple):
        return Range(value[0] * scale, value[1] * scale)
    return Range(value * scale, value * scale)


def _ms(seconds: float) -> int:
    return round(seconds * 1000)


class Builder:
    """Makes model objects as the compiler would, each setting on a line of its own."""

    def __init__(self) -> None:
        self._line = 0

    def span(self) -> Span:
        self._line += 1
        return Span.point(PATH, self._line, 1, 4)

    def spans(self, *keys: str) -> Mapping[str, Span]:
        return MappingProxyType({key: self.span() for key in keys})

    def aircraft(
        self,
        name: str = "AC1",
        position_km: tuple[float, float] = (0.0, 0.0),
        heading_deg: float = 90.0,
        speed_mps: float = 200.0,
        destination_km: tuple[float, float] = (1000.0, 0.0),
    ) -> Aircraft:
        return Aircraft(
            name=name,
            position=Vec2(position_km[0] * KM, position_km[1] * KM),
            heading_rad=heading_deg * DEG,
            speed_mps=speed_mps,
            destination=Vec2(destination_km[0] * KM, destination_km[1] * KM),
            span=self.span(),
            spans=self.spans("position", "heading", "speed", "destination"),
        )

    def area(self, name: str, center_km: tuple[float, float], radius_km: float) -> ForbiddenArea:
        return ForbiddenArea(
            name=name,
            center=Vec2(center_km[0] * KM, center_km[1] * KM),
            radius_m=radius_km * KM,
            span=self.span(),
            spans=self.spans("center", "radius"),
        )

    def layer(
        self,
        name: str,
        period_s: float,
        horizon: int | None = 4,
        speed_mps: Bound = 200.0,
        accel_mps2: Bound = 0.0,
        turn_deg_s: Bound = (-0.5, 0.5),
        separation: bool | None = None,
        lookahead_s: float | None = None,
    ) -> LayerDef:
        keys = ["period", "speed", "accel", "turn", "weights"]
        if horizon is not None:
            keys.append("horizon")
        if lookahead_s is not None:
            keys.append("lookahead")
        if separation is not None:
            keys.append("separation")
        return LayerDef(
            name=name,
            period_ms=_ms(period_s),
            horizon=horizon,
            lookahead_ms=None if lookahead_s is None else _ms(lookahead_s),
            speed=_range(speed_mps),
            accel=_range(accel_mps2),
            turn=_range(turn_deg_s, DEG),
            weights=Weights(destination=1e-4),
            separation=separation,
            span=self.span(),
            spans=self.spans(*keys),
        )

    def single(self, name: str, defn: LayerDef, n_aircraft: int = 1) -> SingleLevel:
        return SingleLevel(
            name=name,
            layer=resolve_layer(defn, Role.SINGLE, n_aircraft),
            span=self.span(),
            spans=self.spans("layer"),
        )

    def bilevel(
        self,
        name: str,
        global_def: LayerDef,
        local_def: LayerDef,
        radius_km: float,
        n_aircraft: int = 1,
        count: int = 2,
        every_s: float | None = None,
        feedback: bool = False,
    ) -> BiLevel:
        every_ms = global_def.period_ms if every_s is None else _ms(every_s)
        keys = ["count", "radius", "feedback"]
        if every_s is not None:
            keys.append("every")
        setpoints = Setpoints(
            count=count,
            every_ms=every_ms,
            radius_m=radius_km * KM,
            feedback=feedback,
            span=self.span(),
            spans=self.spans(*keys),
        )
        default_horizon = local_horizon_for(count, every_ms, local_def.period_ms)
        return BiLevel(
            name=name,
            global_layer=resolve_layer(global_def, Role.GLOBAL, n_aircraft),
            local_layer=resolve_layer(local_def, Role.LOCAL, n_aircraft, default_horizon),
            setpoints=setpoints,
            span=self.span(),
            spans=self.spans("global", "local", "setpoints"),
        )

    def scenario(
        self,
        aircraft: Sequence[Aircraft] = (),
        forbidden: Sequence[ForbiddenArea] = (),
        controllers: Sequence[Controller] = (),
        separation_m: float = 5 * NAUTICAL_MILE_M,
        step_s: float = 1.0,
        duration_s: float | None = 3600.0,
    ) -> Scenario:
        layers: dict[str, LayerDef] = {}
        for controller in controllers:
            for layer in controller.layers:
                layers.setdefault(layer.name, layer.definition)
        settings = Settings(
            title="test",
            duration_ms=None if duration_s is None else _ms(duration_s),
            step_ms=_ms(step_s),
            separation_m=separation_m,
            span=self.span(),
            spans=self.spans("duration", "step", "separation"),
        )
        return Scenario(
            path=PATH,
            source="",
            settings=settings,
            aircraft=tuple(aircraft),
            forbidden=tuple(forbidden),
            layers=tuple(layers.values()),
            controllers=tuple(controllers),
        )

    # The thesis's case studies, as SCENARIOS.md and LANGUAGE.md write them.

    def scenario1(self) -> Scenario:
        ac = self.aircraft("AC1", (0, 0), 90, 250, (2500, 0))
        areas = [
            self.area("row1_a", (400, 25), 50),
            self.area("row1_b", (400, -55), 50),
            self.area("row2_a", (900, -20), 50),
            self.area("row2_b", (900, 60), 50),
        ]
        rough = self.layer("rough", 240, 4, speed_mps=250)
        detailed = self.layer("detailed", 60, 4, speed_mps=250)
        accurate = self.layer("accurate", 60, 16, speed_mps=250)
        return self.scenario(
            [ac],
            areas,
            [
                self.bilevel("blc", rough, detailed, radius_km=10, every_s=120),
                self.single("sl-ac", accurate),
                self.single("sl-rc", rough),
                self.single("sl-dc", detailed),
            ],
            duration_s=3 * 3600,
        )

    def head_on(self) -> Scenario:
        aircraft = [
            self.aircraft("AC1", (0, 0), 90, 200, (140, 0)),
            self.aircraft("AC2", (140, 0), -90, 200, (0, 0)),
        ]
        rough = self.layer("rough", 30, 8, separation=True)
        detailed = self.layer("detailed", 10, 6, separation=False)
        detailed_sep = self.layer("detailed_sep", 10, 6, separation=True)
        accurate = self.layer("accurate", 10, 24, separation=True)
        return self.scenario(
            aircraft,
            [],
            [
                self.bilevel("blc", rough, detailed, radius_km=2, n_aircraft=2),
                self.bilevel("blc-sep", rough, detailed_sep, radius_km=2, n_aircraft=2),
                self.single("sl-ac", accurate, n_aircraft=2),
            ],
            step_s=5,
            duration_s=12 * 60,
        )

    def scenario3(
        self, every_s: float = 300, local_speed: Bound = (180, 200), feedback: bool = True
    ) -> Scenario:
        accel, turn = (-0.1, 0.1), (-0.25, 0.25)
        rough = self.layer("rough", 300, 6, (180, 200), accel, turn)
        detailed = self.layer("detailed", 60, 10, local_speed, accel, turn)
        return self.scenario(
            [self.aircraft("AC1", (0, 0), 90, 200, (1500, 0))],
            [self.area("F1", (600, 10), 75)],
            [
                self.bilevel(
                    "blc", rough, detailed, radius_km=7.65, every_s=every_s, feedback=feedback
                )
            ],
            step_s=5,
        )


@pytest.fixture
def build() -> Builder:
    return Builder()


def layer_def(scenario: Scenario, name: str) -> LayerDef:
    found = scenario.layer(name)
    if found is None:
        raise LookupError(f"no layer {name!r} in the test scenario")
    return found


def codes(diagnostics: Iterable[Diagnostic]) -> list[str]:
    return [d.code for d in diagnostics]


def only(diagnostics: Iterable[Diagnostic], code: str) -> list[Diagnostic]:
    return [d for d in diagnostics if d.code == code]
