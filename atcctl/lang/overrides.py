"""Settings given outside the file (``atcctl sweep --set rough.period=60``).

An override is turned into the text of a block body and parsed like the file, so a bad value
gets the same diagnostics as in the file, pointing into the ``--set`` text instead.
"""

from __future__ import annotations

from dataclasses import dataclass

from atcctl.diagnostics import Diagnostic, Span
from atcctl.lang import ast
from atcctl.lang.parser import parse
from atcctl.lang.schema import setting_of
from atcctl.model.overrides import Override
from atcctl.units import SI_UNIT, Dimension


@dataclass(frozen=True)
class ParsedOverride:
    body: ast.Body
    diagnostics: list[Diagnostic]
    source: str | None  # the text parsed, when it gave a block: diagnostics are drawn on it


def parse_override(override: Override, schema: str) -> ParsedOverride:
    """The override as the body of a block whose settings follow ``schema``."""
    value = override.value.strip()
    last = setting_of(schema, override.keys)
    if last is not None and last.dimension is not Dimension.NONE and _is_number(value):
        value = f"{value} {SI_UNIT[last.dimension]}"
    text = "".join(f"{k} {{ " for k in override.keys[:-1]) + f"{override.keys[-1]} {value}"
    text += " }" * (len(override.keys) - 1)
    source = f"set {override.name} {{ {text} }}"
    parsed = parse(source, override.label)
    if not parsed.blocks:
        return ParsedOverride(
            ast.Body((), Span.point(override.label, 1, 1)), parsed.diagnostics, None
        )
    return ParsedOverride(parsed.blocks[0].body, parsed.diagnostics, source)


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True
