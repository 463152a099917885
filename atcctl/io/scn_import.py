"""``atcctl import-scn``: the aircraft and areas of a BlueSky ``.scn`` file, as atcctl's model.

It reads the lines as BlueSky's ``readscn`` does (comments, continuation lines, the
``HH:MM:SS.hh>`` prefix, several commands on a line split at ``;``) and their arguments as
BlueSky's stack splits them (at commas and spaces; quotes keep spaces), then keeps the subset an
``.atc`` file can hold: ``CRE`` at 00:00:00, with the aircraft's ``DEST`` (else its last
``ADDWPT``), and ``CIRCLE``. Everything else becomes a diagnostic that points at the line and
says why it was skipped (codes in :mod:`atcctl.io.scn_codes`). The numbers are rounded to what
``export-scn`` writes exactly: positions and radii to the millimetre, speeds to 0.1 mm/s.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

from atcctl.diagnostics import Diagnostic, Severity, Span, capped, sort_key
from atcctl.io.bluesky import (
    FT_M,
    KT_MPS,
    MAX_SCALE_ERROR,
    NM_M,
    Origin,
    cas_to_tas,
    mach_to_tas,
    parse_time,
)
from atcctl.io.scn_codes import BAD, FAR, IGNORED, LATER, ROUTE, SKIPPED
from atcctl.model.scenario import Aircraft, ForbiddenArea, Vec2
from atcctl.units import UNITS

READ = ("CRE", "CREATE", "DEST", "ADDWPT", "CIRCLE")
# bluesky.stack.argparser.re_getarg: an argument ends at a space or a comma; quotes keep both
_ARG = re.compile(r'\s*[\'"]?((?<=[\'"])[^\'"]*|(?<![\'"])[^\s,]*)[\'"]?\s*,?\s*(.*)')
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_-]*")
_RESERVED = {*UNITS, "extends"}
_ROUTE_SETTINGS = {"FLYBY", "FLYOVER", "FLYTURN"}
_ROUTE_PAIRS = {"TURNRAD", "TURNRADIUS", "TURNSPD", "TURNSPEED", "TURNHDGRATE", "TURNHDG"}
_ROUTE_PAIRS |= {"TURNHDGR", "TURNBANK", "TURNPHI"}
_CASMACH_THRESHOLD_MPS = 2.0  # bluesky.tools.aero.casmach_thr: below it a speed is a Mach number


@dataclass(frozen=True)
class Imported:
    aircraft: tuple[Aircraft, ...]
    forbidden: tuple[ForbiddenArea, ...]
    diagnostics: tuple[Diagnostic, ...]  # sorted, at most 50 of a code (the rest counted)

    @property
    def errors(self) -> int:
        return sum(d.count for d in self.diagnostics if d.is_error)


@dataclass(frozen=True)
class _Arg:
    text: str
    start: int  # offsets in the command line
    end: int


@dataclass
class _Line:
    """One scenario line as BlueSky joins it (a line ending in '\\' continues on the next):
    its text, and where each piece of it is in the file, for the spans."""

    text: str
    pieces: list[tuple[int, int, int]]  # offset in text, line, column of that offset (1-based)
    path: str

    def span(self, start: int, end: int) -> Span:
        offset, line, column = next(p for p in reversed(self.pieces) if p[0] <= start)
        width = max(1, min(end, self._piece_end(offset)) - start)
        return Span.point(self.path, line, column + start - offset, width)

    def _piece_end(self, offset: int) -> int:
        later = [p[0] for p in self.pieces if p[0] > offset]
        return later[0] if later else len(self.text)


class _Bad(Exception):
    def __init__(self, message: str, at: _Arg | None = None, hint: str | None = None) -> None:
        super().__init__(message)
        self.at, self.hint = at, hint


@dataclass
class _Plane:
    name: str
    line: _Line
    at: _Arg
    start: tuple[float, float]  # lat, lon
    heading_deg: float
    speed_mps: float
    waypoints: list[tuple[tuple[float, float], _Line, _Arg]] = field(default_factory=list)
    dest: tuple[tuple[float, float], _Line, _Arg] | None = None


@dataclass
class _Reader:
    path: str
    origin: Origin
    diagnostics: list[Diagnostic] = field(default_factory=list)
    planes: dict[str, _Plane] = field(default_factory=dict)  # by BlueSky's (upper-case) name
    areas: dict[str, tuple[ForbiddenArea, _Line]] = field(default_factory=dict)
    far_reported: bool = False

    def report(
        self, code: str, message: str, line: _Line, at: _Arg, hint: str | None = None
    ) -> None:
        severity = Severity.ERROR if code.startswith("E") else Severity.WARNING
        span = line.span(at.start, at.end)
        self.diagnostics.append(Diagnostic(code, severity, message, span, hint))

    def command(self, t: float, line: _Line, start: int, end: int) -> None:
        args = _split(line.text, start, end)
        if not args or not args[0].text:
            return
        head, rest = args[0], args[1:]
        name = head.text.upper()
        whole = _Arg(line.text[start:end].strip(), head.start, max(head.end, args[-1].end))
        shown = " ".join(line.text[start:end].split())
        if name not in READ:
            self.report(
                SKIPPED,
                f"skipped '{shown}': import-scn reads CRE, DEST, ADDWPT and CIRCLE",
                line,
                whole,
            )
            return
        if t > 0:
            self.report(
                LATER,
                f"skipped '{shown}' at {t:g} s: atcctl's aircraft and areas all exist from time 0",
                line,
                whole,
                "give it the time prefix 00:00:00.00 to import it",
            )
            return
        try:
            if name in ("CRE", "CREATE"):
                self._cre(line, head, rest)
            elif name == "CIRCLE":
                self._circle(line, head, rest)
            else:
                self._route(name, line, head, rest)
        except _Bad as e:
            self.report(BAD, f"skipped '{shown}': {e}", line, e.at or whole, e.hint)

    def _position(self, line: _Line, args: list[_Arg], k: int, what: str) -> tuple[float, float]:
        if k >= len(args) or not args[k].text:
            raise _Bad(f"no {what}", args[-1] if args else None, "write it as LAT,LON")
        if not _islat(args[k].text):
            raise _Bad(
                f"the {what} '{args[k].text}' is a name: atcctl has no navigation database",
                args[k],
                "write the position as LAT,LON in degrees",
            )
        if k + 1 >= len(args) or not args[k + 1].text:
            raise _Bad(f"the {what} has a latitude but no longitude", args[k])
        lat, lon = _lat(args[k]), _lon(args[k + 1])
        error = self.origin.scale_error(lat)
        if error > MAX_SCALE_ERROR and not self.far_reported:
            self.far_reported = True  # once per file: the hint is the same for every position
            self.report(
                FAR,
                f"latitude {lat:g}° is far from the origin's ({self.origin}): east-west "
                f"distances here come out {error:.0%} off",
                line,
                args[k],
                f"give --origin near the scenario, e.g. --origin {lat:.2f},{lon:.2f}",
            )
        return lat, lon

    def _cre(self, line: _Line, head: _Arg, args: list[_Arg]) -> None:
        acid = _name(args, 0, "an aircraft name", head)
        if acid.text.upper() in self.planes:
            other = self.planes[acid.text.upper()]
            raise _Bad(
                f"aircraft '{acid.text}' already exists (line {other.line.span(0, 1).line})",
                acid,
            )
        start = self._position(line, args, 2, "position")
        if len(args) > 7:
            raise _Bad(f"CRE takes 7 arguments, but {len(args)} were given", args[7])
        wanted = ((4, "heading"), (5, "altitude"), (6, "speed"))
        missing = [what for k, what in wanted if k >= len(args) or not args[k].text]
        if missing:
            named = ", ".join(missing[:-1]) + " or " * (len(missing) > 1) + missing[-1]
            raise _Bad(
                f"no {named} (BlueSky defaults them; atcctl's aircraft need them)",
                args[-1],
                "write CRE acid,type,lat,lon,hdg,alt,spd",
            )
        heading = _heading(args[4])
        altitude = _altitude(args[5])
        speed = _speed(args[6], altitude)
        self.planes[acid.text.upper()] = _Plane(acid.text, line, acid, start, heading, speed)

    def _plane(self, args: list[_Arg], head: _Arg) -> _Plane:
        if not args or not args[0].text:
            raise _Bad("no aircraft", head)
        plane = self.planes.get(args[0].text.upper())
        if plane is None:
            raise _Bad(f"no aircraft '{args[0].text}' was created before this line", args[0])
        return plane

    def _route(self, name: str, line: _Line, head: _Arg, args: list[_Arg]) -> None:
        plane = self._plane(args, head)
        words = [a.text.upper().replace("-", "") for a in args[1:]]
        if name == "ADDWPT" and (
            (len(words) == 1 and words[0] in _ROUTE_SETTINGS)
            or (len(words) == 2 and words[0] in _ROUTE_PAIRS)
        ):
            shown = " ".join(a.text for a in args[1:])
            self.report(
                ROUTE,
                f"skipped the route setting '{shown}' of {plane.name}: an atcctl aircraft flies "
                "straight to its destination under its controller",
                line,
                args[1],
            )
            return
        where = self._position(line, args, 1, "waypoint" if name == "ADDWPT" else "destination")
        limit = 7 if name == "ADDWPT" else 4  # acid, lat, lon, then alt, spd, afterwp, beforewp
        if len(args) > limit:
            raise _Bad(f"{name} takes at most {limit} arguments, but {len(args)} were given")
        point = (where, line, _Arg(args[1].text, args[1].start, args[2].end))
        if name == "DEST":
            plane.dest = point
        else:
            plane.waypoints.append(point)

    def _circle(self, line: _Line, head: _Arg, args: list[_Arg]) -> None:
        area = _name(args, 0, "an area name", head)
        if area.text.upper() in self.areas:
            _, other = self.areas[area.text.upper()]
            raise _Bad(f"area '{area.text}' is defined before (line {other.span(0, 1).line})", area)
        lat, lon = self._position(line, args, 1, "centre")
        if len(args) < 4 or not args[3].text:
            raise _Bad("no radius", args[-1], "write CIRCLE name,lat,lon,radius (nm)")
        if len(args) > 6:
            raise _Bad(f"CIRCLE takes at most 6 arguments, but {len(args)} were given", args[6])
        radius = _number(args[3], "a radius in nm")
        if not radius > 0:
            raise _Bad(f"radius {args[3].text} nm is not positive", args[3])
        x, y = self.origin.to_xy(lat, lon)
        f = ForbiddenArea(area.text, Vec2(_mm(x), _mm(y)), _mm(radius * NM_M))
        self.areas[area.text.upper()] = (f, line)

    def aircraft(self) -> list[Aircraft]:
        out = []
        for p in self.planes.values():
            chosen = p.dest or (p.waypoints[-1] if p.waypoints else None)
            if chosen is None:
                self.report(
                    ROUTE,
                    f"skipped aircraft {p.name}: it has no destination (DEST or ADDWPT), and an "
                    "atcctl aircraft needs one",
                    p.line,
                    p.at,
                    f"add 00:00:00.00>DEST {p.name},LAT,LON",
                )
                continue
            dest_line = chosen[1].span(chosen[2].start, chosen[2].end).line
            for _, line, at in p.waypoints:
                if (line, at) != (chosen[1], chosen[2]):
                    self.report(
                        ROUTE,
                        f"skipped a waypoint of {p.name}: an atcctl aircraft flies to one "
                        f"destination, here that of line {dest_line}",
                        line,
                        at,
                    )
            x, y = self.origin.to_xy(*p.start)
            dx, dy = self.origin.to_xy(*chosen[0])
            out.append(
                Aircraft(
                    p.name,
                    Vec2(_mm(x), _mm(y)),
                    math.radians(p.heading_deg),
                    round(p.speed_mps, 4),
                    Vec2(_mm(dx), _mm(dy)),
                )
            )
        return out


def _mm(metres: float) -> float:
    return round(metres, 3) + 0.0  # + 0.0: no -0.0


def _split(text: str, start: int, end: int) -> list[_Arg]:
    """The arguments of ``text[start:end]`` as BlueSky's stack splits them."""
    out: list[_Arg] = []
    at = start
    while at < end:
        match = _ARG.match(text[at:end])
        if match is None:  # cannot happen: every group may be empty
            break
        out.append(_Arg(match.group(1), at + match.start(1), at + match.end(1)))
        step = match.start(2)
        if step == 0:
            break
        at += step
    return out


def _name(args: list[_Arg], k: int, what: str, head: _Arg) -> _Arg:
    if k >= len(args) or not args[k].text:
        raise _Bad(f"no {what}", head)
    arg = args[k]
    if _NAME.fullmatch(arg.text) is None or arg.text in _RESERVED:
        raise _Bad(
            f"'{arg.text}' is not an atcctl name (a letter or '_', then letters, digits, '_' "
            "and '-'; not a unit word)",
            arg,
            "rename it in the .scn file",
        )
    return arg


def _number(arg: _Arg, what: str, text: str | None = None) -> float:
    """``text`` (default: the argument's own) as a finite number, else why ``arg`` is not
    ``what``."""
    try:
        value = float(arg.text if text is None else text)
    except ValueError:
        raise _Bad(f"'{arg.text}' is not {what}", arg) from None
    if not math.isfinite(value):
        raise _Bad(f"'{arg.text}' is not {what}", arg)
    return value


def _islat(text: str) -> bool:
    """bluesky.tools.position.islat: is this a latitude rather than a name?"""
    t = text.upper().strip().strip("-").strip("+").strip(",")
    t = t.replace('"', "").replace("'", "").replace(".", "")
    if t[:1] in ("N", "S") and len(t) > 1:
        t = t[1:]
    try:
        float(t)
    except ValueError:
        return False
    return True


def _degrees(arg: _Arg, text: str, what: str) -> float:
    """Decimal degrees, or degrees'minutes'seconds (', " or °), as bluesky.tools.misc reads them."""
    negative = "-" in text
    if any(mark in text for mark in ("'", '"', "°")):
        parts = text.replace('"', "'").replace("°", "'").split("'")
        value, div = 0.0, 1.0
        for part in (p for p in parts if p):
            try:
                value += abs(float(part)) / div
            except ValueError:
                raise _Bad(f"'{arg.text}' is not a {what}", arg) from None
            div *= 60
        return -value if negative else value
    return _number(arg, f"a {what}", text)


def _lat(arg: _Arg) -> float:
    value = _degrees(arg, arg.text.upper().replace("N", "").replace("S", "-"), "latitude")
    if abs(value) > 90:
        raise _Bad(f"latitude {arg.text} is beyond ±90°", arg)
    return value


def _lon(arg: _Arg) -> float:
    try:
        value = float(arg.text)
    except ValueError:
        value = _degrees(arg, arg.text.upper().replace("E", "").replace("W", "-"), "longitude")
    if not math.isfinite(value) or abs(value) > 360:
        raise _Bad(f"'{arg.text}' is not a longitude", arg)
    return value


def _heading(arg: _Arg) -> float:
    """True heading in degrees (bluesky.tools.misc.txt2hdg, without its magnetic variation)."""
    text = arg.text.upper()
    if not text.replace("T", "").replace("M", "").replace(".", "").replace("-", "").isdigit():
        raise _Bad(f"'{arg.text}' is not a heading in degrees", arg)
    if "M" in text:
        raise _Bad(
            f"the heading '{arg.text}' is magnetic: atcctl has no magnetic variation",
            arg,
            "write the true heading (without M)",
        )
    return _number(_Arg(text.replace("T", ""), arg.start, arg.end), "a heading") % 360.0


def _altitude(arg: _Arg) -> float:
    """Metres (bluesky.tools.misc.txt2alt: FL300, or feet)."""
    text = arg.text.upper()
    try:
        if text.startswith("FL") and len(text) >= 4:
            return 100.0 * int(text[2:]) * FT_M
        return float(text) * FT_M
    except ValueError:
        raise _Bad(f"'{arg.text}' is not an altitude (FL300, or feet)", arg) from None


def _speed(arg: _Arg, altitude_m: float) -> float:
    """The true airspeed of a CAS in kt or a Mach number at ``altitude_m``, as BlueSky's CRE
    reads it (bluesky.tools.misc.txt2spd, then aero.vcasormach)."""
    text = arg.text.upper()
    try:
        value = float(text.replace("M0.", ".").replace("M", ".").replace("..", "."))
    except ValueError:
        raise _Bad(f"'{arg.text}' is not a speed (CAS in kt, or a Mach number)", arg) from None
    if not (0.1 < value < 1.0 or "M" in text):
        value *= KT_MPS
    if 0.1 < value < _CASMACH_THRESHOLD_MPS:
        tas = mach_to_tas(value, altitude_m)
    else:
        tas = cas_to_tas(value, altitude_m) if value > 0 else 0.0
    if not (math.isfinite(tas) and tas > 0):
        raise _Bad(f"speed '{arg.text}' is not positive: atcctl's aircraft fly", arg)
    return tas


def _lines(source: str, path: str) -> list[tuple[_Line | None, int, str]]:
    """The scenario's lines as BlueSky's readscn takes them: (the line, or None with the line
    number and text of one it skips that is not a comment or blank)."""
    out: list[tuple[_Line | None, int, str]] = []
    pending: _Line | None = None
    for number, raw in enumerate(source.split("\n"), start=1):
        stripped = raw.strip()
        if len(stripped) < 10 or stripped[0] == "#":
            if stripped and stripped[0] != "#":
                out.append((None, number, raw))
            continue
        column = raw.index(stripped[0]) + 1
        if pending is None:
            pending = _Line("", [], path)
        pending.pieces.append((len(pending.text), number, column))
        pending.text += stripped
        if pending.text.endswith("\\"):
            pending.text = pending.text[:-1].rstrip() + " "
            continue
        out.append((pending, number, raw))
        pending = None
    return out


def import_scn(source: str, path: str, origin: Origin) -> Imported:
    """The aircraft and areas of the scenario ``source`` (read from ``path``) in atcctl's plane
    about ``origin``, with a diagnostic for each line or command it skips."""
    reader = _Reader(path, origin)
    for line, number, raw in _lines(source, path):
        if line is None:
            column = raw.index(raw.strip()[0]) + 1
            reader.diagnostics.append(
                Diagnostic(
                    IGNORED,
                    Severity.WARNING,
                    "skipped a line shorter than 10 characters: BlueSky does not read it",
                    Span.point(path, number, column, len(raw.strip())),
                )
            )
            continue
        body = line.text.split("#")[0].rstrip()
        prompt = body.find(">")
        try:
            if prompt < 0:
                raise ValueError
            t = parse_time(body[:prompt])
        except (ValueError, IndexError):
            reader.diagnostics.append(
                Diagnostic(
                    IGNORED,
                    Severity.WARNING,
                    "skipped a line without a time prefix HH:MM:SS.hh>: BlueSky does not read it",
                    line.span(0, len(body)),
                    "begin it with 00:00:00.00> to have it read",
                )
            )
            continue
        at = prompt + 1
        for piece in body[at:].split(";"):
            reader.command(t, line, at, at + len(piece))
            at += len(piece) + 1
    aircraft = reader.aircraft()
    areas = [f for f, _ in reader.areas.values()]
    listed = sorted(capped(reader.diagnostics), key=sort_key)
    return Imported(tuple(aircraft), tuple(areas), tuple(listed))
