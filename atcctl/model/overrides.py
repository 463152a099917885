"""A setting given outside the file, as data: what ``sweep --set`` makes, the compiler applies
and a run logs. Kept apart from the run records so that the compiler (and with it lint) imports
no numpy."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from atcctl.model.fields import RecordError


@dataclass(frozen=True)
class Override:
    """A setting given outside the file (``atcctl sweep --set rough.period=60``): ``keys`` is
    the path inside block ``name`` (``("period",)``, ``("setpoints", "radius")``), ``value`` the
    value as it would be written in the file. A bare number for a quantity is in SI units. A run
    logs the overrides it ran with, so that ``report`` compiles the same scenario again."""

    name: str
    keys: tuple[str, ...]
    value: str

    @property
    def label(self) -> str:
        return f"--set {self.name}.{'.'.join(self.keys)}={self.value}"

    def to_json(self) -> dict[str, Any]:
        return {"name": self.name, "keys": list(self.keys), "value": self.value}

    @classmethod
    def from_json(cls, doc: Any) -> Override:
        if (
            not isinstance(doc, dict)
            or not isinstance(doc.get("name"), str)
            or not isinstance(doc.get("value"), str)
            or not isinstance(doc.get("keys"), list)
            or not all(isinstance(k, str) for k in doc["keys"])
        ):
            raise RecordError(
                f"an override of /atcctl/run should be {{name, keys, value}} strings, found {doc!r}"
            )
        return cls(doc["name"], tuple(doc["keys"]), doc["value"])
