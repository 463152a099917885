"""A block's body → its settings by key, checked against the schema (atcctl/lang/schema.py).

The ``Collector`` is the state one compilation shares between the blocks: the diagnostics found
so far, the settings already reported as misspelt, and the ``--set`` overrides, which are merged
into the block they name as if written at its end.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from atcctl.diagnostics import Diagnostic, Severity, Span, did_you_mean
from atcctl.lang import ast
from atcctl.lang.overrides import parse_override
from atcctl.lang.schema import SCHEMAS, ValueKind, required_keys
from atcctl.lang.values import Nested, Raw, Values
from atcctl.model.overrides import Override


@dataclass
class Collector:
    overrides: tuple[Override, ...] = ()
    diagnostics: list[Diagnostic] = field(default_factory=list)
    # the text of each --set override, for drawing diagnostics that point into it
    override_sources: dict[str, str] = field(default_factory=dict)
    misspelt: set[tuple[str, str]] = field(default_factory=set)  # (owner, the key it meant)

    def error(self, code: str, message: str, span: Span | None, hint: str | None = None) -> None:
        self.diagnostics.append(Diagnostic(code, Severity.ERROR, message, span, hint))

    def values(self, raw: Raw, schema: str, owner: str) -> Values:
        return Values(self, raw, schema, owner)

    def collect(self, body: ast.Body, schema: str, owner: str, block: str | None = None) -> Raw:
        """The settings of ``body`` by key, checked against ``schema``; ``block``: the name of
        the top-level block they are, whose ``--set`` overrides are merged in."""
        keys = SCHEMAS[schema]
        raw: Raw = {}
        for s in body.settings:
            spec = keys.get(s.key)
            if spec is None:
                guess = self.unknown_setting(s, schema, owner)
                if guess is not None:
                    # "hedding" already says "did you mean 'heading'": no "has no 'heading'" too
                    self.misspelt.add((owner, guess))
                continue
            if s.key in raw:
                prev = raw[s.key]
                line = (prev.setting if isinstance(prev, Nested) else prev).key_span.line
                self.error(
                    "E107",
                    f"'{s.key}' is set twice in {owner} (first at line {line})",
                    s.key_span,
                    "remove one of them",
                )
                continue
            if spec.kind is ValueKind.BLOCK:
                if not isinstance(s.value, ast.Body):
                    self.error(
                        "E106",
                        f"'{s.key}' in {owner} expects a block {{ … }}, found a value",
                        s.value.span,
                        f"write {spec.example}",
                    )
                    continue
                assert spec.block is not None
                inner = self.collect(s.value, spec.block, f"{s.key} of {owner}")
                raw[s.key] = Nested(
                    {k: v for k, v in inner.items() if isinstance(v, ast.Setting)}, s
                )
            else:
                if isinstance(s.value, ast.Body):
                    self.error(
                        "E106",
                        f"'{s.key}' in {owner} expects {spec.expects()}, found a block {{ … }}",
                        s.value.span,
                        f"write {spec.example}",
                    )
                    continue
                raw[s.key] = s
        # An override names a top-level block; a nested body ("weights of layer X") is merged
        # with its block's override, as the override's own body.
        for override in self.overrides if block is not None else ():
            if override.name == block:
                parsed = parse_override(override, schema)
                self.diagnostics.extend(parsed.diagnostics)
                if parsed.source is not None:
                    self.override_sources[override.label] = parsed.source
                raw = merge(raw, self.collect(parsed.body, schema, owner))
        return raw

    def unknown_setting(self, s: ast.Setting, schema: str, owner: str) -> str | None:
        """Report ``s`` as unknown in ``schema``; the key it was probably meant to be."""
        keys = SCHEMAS[schema]
        guess = did_you_mean(s.key, keys)
        elsewhere = [k for k, sch in SCHEMAS.items() if s.key in sch and k != schema]
        if guess:
            hint = ""
        elif elsewhere:
            hint = (
                f"'{s.key}' is a setting of {' and '.join(elsewhere)}; {owner} takes "
                + ", ".join(keys)
            )
        else:
            hint = f"{owner.split(' ')[0]} takes: " + ", ".join(keys)
        message = f"unknown setting '{s.key}' in {owner}"
        if guess:
            message += f" — did you mean '{guess}'?"
            hint = f"replace '{s.key}' with '{guess}'"
        self.error("E102", message, s.key_span, hint)
        return guess

    def require(self, values: Values, span: Span) -> bool:
        """Whether every required key is there; each missing one not already reported as
        misspelt is reported at ``span``."""
        missing = [k for k in required_keys(values.schema) if k not in values]
        for k in missing:
            if (values.owner, k) in self.misspelt:
                continue
            self.error(
                "E108",
                f"{values.owner} has no '{k}'",
                span,
                f"add it, e.g. {SCHEMAS[values.schema][k].example}",
            )
        return not missing


def merge(base: Raw, own: Raw) -> Raw:
    """``extends``: the parent's settings, then the layer's own; nested blocks merge key by key."""
    out = dict(base)
    # horizon and lookahead say the same thing: a layer that gives one replaces the other
    for key, other in (("horizon", "lookahead"), ("lookahead", "horizon")):
        if key in own:
            out.pop(other, None)
    for key, value in own.items():
        prev = out.get(key)
        if isinstance(prev, Nested) and isinstance(value, Nested):
            out[key] = Nested({**prev.entries, **value.entries}, value.setting)
        else:
            out[key] = value
    return out
