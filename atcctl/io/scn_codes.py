"""The codes of ``atcctl import-scn``'s diagnostics, with their explanations for
``atcctl lint --explain CODE``. Each points at the line of the ``.scn`` file it is about."""

from __future__ import annotations

from atcctl.diagnostics import CodeInfo, Severity

_E, _W = Severity.ERROR, Severity.WARNING

SKIPPED, IGNORED, LATER, ROUTE, BAD, FAR = "W301", "W302", "W303", "W304", "E305", "W306"

SCN_CODES: tuple[CodeInfo, ...] = (
    CodeInfo(
        SKIPPED,
        "scn-skipped-command",
        _W,
        "a BlueSky command that import-scn does not read",
        "import-scn reads the part of a BlueSky scenario that an .atc file can hold: aircraft "
        "(CRE), their destinations (DEST, or the last ADDWPT) and circular areas (CIRCLE), all "
        "at 00:00:00. Every other command (HDG, SPD, ALT, ASAS, PAN, DEL, …) is skipped and "
        "reported here; the .atc's controller decides what the aircraft do.",
    ),
    CodeInfo(
        IGNORED,
        "scn-not-a-command",
        _W,
        "a line that BlueSky itself does not read",
        "BlueSky reads a scenario line as `HH:MM:SS.hh>COMMAND args` (hours and minutes whole, "
        "seconds with a fraction); it skips comments (`#`), blank lines, lines shorter than "
        "10 characters and lines whose time prefix does not parse. import-scn skips them too "
        "and reports those that are not comments or blank, in case one was meant as a command.",
    ),
    CodeInfo(
        LATER,
        "scn-later-command",
        _W,
        "an aircraft, destination or area defined after 00:00:00",
        "Every atcctl aircraft starts at time 0 and every forbidden area exists from the start, "
        "so a CRE, DEST, ADDWPT or CIRCLE with a later time prefix is skipped. Move it to "
        "00:00:00.00 (with the aircraft's position at that time) to import it.",
    ),
    CodeInfo(
        ROUTE,
        "scn-route",
        _W,
        "a route that an atcctl aircraft cannot fly",
        "An atcctl aircraft has one destination: its DEST, else its last ADDWPT. The route's "
        "other waypoints are skipped, and an aircraft with no destination at all is skipped "
        "(atcctl's aircraft need one). Route settings (ADDWPT acid FLYBY, TURNRAD …) are "
        "skipped too.",
    ),
    CodeInfo(
        BAD,
        "scn-bad-arguments",
        _E,
        "a CRE, DEST, ADDWPT or CIRCLE whose arguments import-scn cannot read",
        "The command's arguments are missing or malformed: a number that does not parse, a "
        "position given by name (a navaid or an airport: atcctl has no navigation database; "
        "write LAT,LON), a magnetic heading, an aircraft that was not created before, a name "
        "used twice or one that is not an atcctl name, a CRE without heading, altitude or "
        "speed (BlueSky defaults them; atcctl's aircraft need them), a radius that is not "
        "positive. Nothing is written while a command has errors: fix the line or delete it.",
    ),
    CodeInfo(
        FAR,
        "scn-far-from-origin",
        _W,
        "a position where the projection's scale is off by more than 1 %",
        "import-scn maps latitude and longitude to atcctl's plane by an equirectangular "
        "projection about --origin (default 0,0). It is true to scale along the origin's "
        "latitude; at another latitude φ the east-west distances are off by the ratio "
        "cos φ0 / cos φ. Give an --origin near the scenario (its centre, e.g. "
        "--origin 52.3,4.76 for BlueSky's scenarios about Amsterdam).",
    ),
)
