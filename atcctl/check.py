"""A file's full check, as ``atcctl lint`` runs it: read, compile, then the design rules."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from atcctl.diagnostics import CodeInfo, Diagnostic, capped, sort_key
from atcctl.io.scn_codes import SCN_CODES
from atcctl.lang.codes import LANG_CODES
from atcctl.lang.compile import Override, compile_source
from atcctl.lang.source import decode_source, read_source
from atcctl.lint import RULE_INFOS, lint_scenario
from atcctl.model.scenario import Scenario


@dataclass(frozen=True)
class FileReport:
    path: str
    source: str
    diagnostics: tuple[Diagnostic, ...]
    scenario: Scenario | None  # None when the file has errors

    @property
    def errors(self) -> int:
        """Errors found, with those not listed (``Diagnostic.more``)."""
        return sum(d.count for d in self.diagnostics if d.is_error)

    @property
    def warnings(self) -> int:
        return sum(d.count for d in self.diagnostics) - self.errors


def check_source(source: str, path: str, overrides: Sequence[Override] = ()) -> FileReport:
    compiled = compile_source(source, path, overrides)
    diagnostics = list(compiled.diagnostics)
    scenario = compiled.scenario
    if scenario is not None:
        # The design rules need a whole model, so they run once the file compiles.
        diagnostics += lint_scenario(scenario)
        if any(d.is_error for d in diagnostics):
            scenario = None
    listed = sorted(capped(diagnostics), key=sort_key)
    return FileReport(path, source, tuple(listed), scenario)


def check_file(path: Path | str) -> FileReport:
    """Raises OSError when the file cannot be read at all."""
    source, problems = read_source(path)
    if source is None:
        return FileReport(str(path), "", tuple(problems), None)
    return check_source(source, str(path))


STDIN_NAME = "<stdin>"  # the path that diagnostics give a scenario read from standard input


def check_stream(data: bytes) -> FileReport:
    """The report of a scenario given as bytes (standard input: ``atcctl lint -``, which
    reads at most MAX_SOURCE_BYTES + 1 of them: more is too large, E011, however much)."""
    source, problems = decode_source(data, STDIN_NAME)
    if source is None:
        return FileReport(STDIN_NAME, "", tuple(problems), None)
    return check_source(source, STDIN_NAME)


def all_codes() -> dict[str, CodeInfo]:
    """Every code atcctl reports: the language's, the design rules' and import-scn's."""
    return {info.code: info for info in (*LANG_CODES, *RULE_INFOS, *SCN_CODES)}
