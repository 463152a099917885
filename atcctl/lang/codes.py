"""The codes of the front end's diagnostics (syntax, file, names, units), with their explanations
for ``atcctl lint --explain CODE``. The model's design rules have theirs in ``atcctl.lint``."""

from __future__ import annotations

from atcctl.diagnostics import CodeInfo, Severity
from atcctl.lang.source import MAX_SOURCE_BYTES

_E = Severity.ERROR

LANG_CODES: tuple[CodeInfo, ...] = (
    CodeInfo(
        "E001",
        "syntax",
        _E,
        "the text does not follow the grammar",
        "A token appeared where the grammar expects something else. The message says what "
        "was expected in words. Blocks are `KIND NAME { settings }`; settings are "
        "`key value` or `key { settings }`; values are quantities (`250 m/s`), vectors "
        "(`(0, 0) km`), ranges (`180 .. 220 m/s`, `±0.5 deg/s`) or names.",
    ),
    CodeInfo(
        "E002",
        "unclosed-brace",
        _E,
        "a '{' is never closed",
        "A block's '{' has no matching '}' before the next block begins (or before the end "
        "of the file). atcctl closes it there so that the rest of the file is still "
        "checked; add the '}' where the message says.",
    ),
    CodeInfo(
        "E003",
        "unmatched-brace",
        _E,
        "a '}' closes nothing",
        "A '}' appears outside any block. Remove it, or add the '{' it was meant to close.",
    ),
    CodeInfo(
        "E004",
        "invalid-character",
        _E,
        "a character the language does not use",
        "The file contains a character no token starts with (often a typographic minus "
        "'−' or quote copied from a document), or a title string that does not end on its "
        "line. Replace or remove it.",
    ),
    CodeInfo(
        "E005",
        "expected-brace",
        _E,
        "a block header is not followed by '{'",
        'After `KIND NAME` (or `layer NAME extends OTHER`, or `scenario "title"`) the '
        "block's settings must follow in braces.",
    ),
    CodeInfo(
        "E010",
        "not-utf8",
        _E,
        "the file is not UTF-8 text",
        "Scenario files are UTF-8 text. The file has bytes that are not valid UTF-8 (is it "
        "a binary file, or saved in another encoding?). Re-save it as UTF-8.",
    ),
    CodeInfo(
        "E011",
        "file-too-large",
        _E,
        "the file exceeds the size limit",
        f"atcctl reads scenario files of at most {MAX_SOURCE_BYTES >> 20} MiB; a larger file is "
        "almost certainly "
        "not a scenario. Split generated scenarios or check the path.",
    ),
    CodeInfo(
        "E101",
        "unknown-block",
        _E,
        "an unknown block kind",
        "Top-level blocks are `scenario`, `aircraft`, `forbidden`, `layer` and `controller`, "
        "and the generators `encounter`, `circle` and `traffic` (docs/language.md, 'Generated "
        "scenarios'), which compile to aircraft and forbidden areas.",
    ),
    CodeInfo(
        "E102",
        "unknown-setting",
        _E,
        "a setting the block does not have",
        "Each block has a fixed set of settings (docs/language.md, 'Blocks and settings'); a "
        "misspelt one is reported with the closest known name.",
    ),
    CodeInfo(
        "E103",
        "wrong-dimension",
        _E,
        "a unit of the wrong dimension",
        "The setting expects a quantity of one dimension (length, time, angle, speed, "
        "acceleration, turn rate) and the unit written is of another, e.g. `period 30 km`.",
    ),
    CodeInfo(
        "E104",
        "missing-unit",
        _E,
        "a number without a unit where a quantity is expected",
        "Physical quantities carry units: `speed 250 m/s`, not `speed 250`. Only counts "
        "(horizon, count, max_iterations) and weights are plain numbers.",
    ),
    CodeInfo(
        "E105",
        "unknown-unit",
        _E,
        "a word after a number that is not a unit",
        "Units are m km nm ft, s min h, deg rad, m/s kt km/h, m/s2 (m/s^2), deg/s rad/s.",
    ),
    CodeInfo(
        "E106",
        "wrong-value-kind",
        _E,
        "a value of the wrong shape",
        "The setting expects a different kind of value: a vector `(x, y) km` for "
        "positions, a range or a single quantity for bounds, a name for layer references, a "
        "block `{ … }` for weights, sqp and setpoints.",
    ),
    CodeInfo(
        "E107",
        "duplicate-setting",
        _E,
        "a setting written twice in one block",
        "Each setting may appear once per block; remove one. (A layer that `extends` "
        "another may override the parent's settings: that is not a duplicate.)",
    ),
    CodeInfo(
        "E108",
        "missing-setting",
        _E,
        "a required setting is missing",
        "Aircraft need position, heading, speed and destination; forbidden areas center "
        "and radius; layers period, speed and turn; setpoints a radius. Generators: an "
        "encounter needs angle, speed and time_to_conflict; a circle aircraft, radius and "
        "speed; traffic aircraft, radius and speed, and its areas block count and radius.",
    ),
    CodeInfo(
        "E109",
        "duplicate-name",
        _E,
        "two blocks of one kind share a name",
        "Names identify aircraft, areas, layers and controllers in logs and references, so "
        "they must be unique within their kind. A generator names what it makes after itself "
        "(circle ring makes ring1, ring2, …; traffic sector's areas are sector_area1, …), and "
        "those names must not be taken either.",
    ),
    CodeInfo(
        "E110",
        "undefined-layer",
        _E,
        "a reference to a layer that does not exist",
        "`extends`, `layer`, `global` and `local` name a layer defined in the same file.",
    ),
    CodeInfo(
        "E111",
        "extends-cycle",
        _E,
        "layers extend each other in a cycle",
        "`extends` copies the settings of another layer; a chain that comes back to its "
        "start has no first layer to copy from.",
    ),
    CodeInfo(
        "E112",
        "invalid-number",
        _E,
        "a value out of its domain",
        "Periods, steps, durations, radii, separations, speeds and tolerances must be "
        "positive; horizons and counts positive whole numbers (at most 10⁹); weights "
        "non-negative; times whole milliseconds (the scheduler's clock is exact). Numbers "
        "must be finite and below 10³⁰⁰, and a quantity, once in SI units, at most 10⁹ m for "
        "lengths, 10⁹ s for times, 10⁶ m/s for speeds, 10⁶ m/s2, 10⁶ rad and 10⁶ rad/s: far "
        "beyond any scenario, and within what the design rules can compute with (they square "
        "speed × period and sums of lengths). A larger value is almost always a wrong exponent "
        "or unit.",
    ),
    CodeInfo(
        "E113",
        "empty-range",
        _E,
        "a range whose low end is above its high end",
        "Write ranges LOW .. HIGH; `±X` is -X .. X.",
    ),
    CodeInfo(
        "E114",
        "invalid-word",
        _E,
        "a word that is not one of the setting's choices",
        "Booleans are `on`/`off`; `model` is exact or euler; sqp `mode` full or rti; "
        "setpoints `target` final or next.",
    ),
    CodeInfo(
        "E115",
        "second-scenario",
        _E,
        "more than one scenario block",
        "A file describes one experiment: one optional `scenario` block.",
    ),
    CodeInfo(
        "E116",
        "bad-header",
        _E,
        "a block header of the wrong form",
        "`scenario` takes a quoted title; other blocks take a name; only layers may "
        "`extends` another.",
    ),
    CodeInfo(
        "E117",
        "controller-shape",
        _E,
        "a controller that is neither single- nor bi-level",
        "A controller is `{ layer NAME }` (single-level) or `{ global NAME  local NAME  "
        "setpoints { radius … } }` (bi-level), not a mix and not a part of one.",
    ),
    CodeInfo(
        "E118",
        "horizon",
        _E,
        "a layer's horizon is missing or inconsistent",
        "A layer gives `horizon N` or `lookahead T` (N = T / period, which must divide "
        "exactly), not both. Only a bi-level controller's local layer may omit both: it "
        "then gets the smallest horizon that reaches the last setpoint (eq. 13).",
    ),
    CodeInfo(
        "E119",
        "generator-impossible",
        _E,
        "a generator block asks for what no placement can give",
        "An `encounter`, `circle` or `traffic` block whose settings cannot all hold: more "
        "traffic aircraft than fit on the sector's boundary at the spacing (n points at least "
        "s apart fit on a circle of radius R while 2·R·sin(π/n) ≥ s: the message gives the "
        "count, spacing or radius that would fit), two encounter aircraft on the same heading "
        "at the same speed (they never converge: give another angle, or a speed range for an "
        "overtake), an encounter `offset` with more than two aircraft (it is the closest "
        "approach of a pair), forbidden areas larger than the sector, or traffic with both "
        "`entry` and `interval`. Change the setting the message points at.",
    ),
    CodeInfo(
        "E120",
        "generator-placement",
        _E,
        "a traffic block's random draws found no placement",
        "`traffic` places its aircraft one after another, each drawn until it keeps the "
        "spacing from those placed before it, and its forbidden areas likewise; after 2,048 "
        "draws for one aircraft or area it gives up. Random placement fills only about three "
        "quarters of what fits evenly spaced, so a request near that limit can fail for one "
        "seed and not another. Try another seed, or ask for fewer aircraft (or areas), a "
        "smaller spacing or a larger sector.",
    ),
)
