"""Source text → syntax tree (``atcctl.lang.ast``) and syntax diagnostics.

The file is lexed once, split into top-level blocks by brace matching, and each block is parsed
on its own with Lark's LALR parser. So one broken block does not hide the errors of the others,
and a missing '}' is found where the next block begins instead of at the end of the file.

One module (over 500 lines) on purpose: the lexing, the split into blocks, the recovery and the
syntax messages are one pass over one token stream, and each step needs the others' positions.
The syntax itself is grammar/atc.lark; docs/language.md describes it for users.
"""

from __future__ import annotations

import functools
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from lark import Lark, Token, Tree
from lark.exceptions import UnexpectedCharacters, UnexpectedInput, UnexpectedToken
from lark.lexer import BasicLexer, LexerState
from lark.utils import TextSlice

from atcctl.diagnostics import Capped, Diagnostic, Severity, Span, did_you_mean
from atcctl.lang import ast
from atcctl.lang.schema import ALL_KEYS, BLOCK_EXAMPLES, BLOCK_KINDS, SCHEMAS
from atcctl.units import UNITS

MAX_LEXICAL_ERRORS = 50
# Braces nest at most this deep in a block (the language needs two: layer L { weights { … } });
# deeper, the block is not parsed: building its tree would exhaust Python's recursion.
MAX_NESTING = 32

_VALUE_START = {"NUMBER", "LPAR", "PLUSMINUS", "LBRACE"}


def _grammar_text() -> str:
    # Installed wheels carry the grammar inside the package; a source checkout has it at the top.
    packaged = resources.files("atcctl").joinpath("grammar/atc.lark")
    if packaged.is_file():
        return packaged.read_text(encoding="utf-8")
    return (Path(__file__).resolve().parents[2] / "grammar" / "atc.lark").read_text(
        encoding="utf-8"
    )


@functools.cache
def _lark() -> Lark:
    return Lark(_grammar_text(), parser="lalr", lexer="basic", maybe_placeholders=True)


@functools.cache
def _lexer() -> BasicLexer:
    # Lark's own lex() builds a lexer on each call; this one is built once and driven directly,
    # so that lexing can go on after a bad character.
    return BasicLexer(_lark().lexer_conf)


@dataclass
class ParseResult:
    blocks: list[ast.Block] = field(default_factory=list)
    diagnostics: list[Diagnostic] = field(default_factory=list)
    # (kind, name) of blocks that did not parse: references to them are not reported again
    broken: set[tuple[str, str]] = field(default_factory=set)


def parse(source: str, path: str) -> ParseResult:
    result = ParseResult()
    # Capped as they come: a garbage file's 200,000 diagnostics are counted, not kept.
    diagnostics = Capped()
    tokens = _lex(source, path, diagnostics)
    for chunk in _split_blocks(tokens, path, diagnostics):
        kind = str(chunk[0]) if chunk[0].type == "NAME" else ""
        name = str(chunk[1]) if len(chunk) > 1 and chunk[1].type in ("NAME", "STRING") else ""
        error = _too_deep(chunk, path)
        block = None
        if error is None:
            block, error = _parse_block(_mark_bogus_units(chunk), path)
        if error is not None:
            diagnostics.append(error)
            result.broken.add((kind, name))
        if block is not None:
            result.blocks.append(block)
    result.diagnostics = diagnostics.listed()
    return result


# --- lexing ----------------------------------------------------------------------------------


def _span(tok: Token, path: str) -> Span:
    return Span(path, tok.line or 1, tok.column or 1, tok.end_line or 1, tok.end_column or 1)


def _lex(source: str, path: str, diagnostics: Capped) -> list[Token]:
    """Tokens of the whole file, in one pass: a bad character is reported and stepped over (an
    unterminated title is repaired), and lexing goes on from there, never from the start."""
    lexer = _lexer()
    state = LexerState(TextSlice.cast_from(source))
    tokens: list[Token] = []
    errors = 0
    while True:
        try:
            tokens.extend(lexer.lex(state, None))
            return tokens
        except UnexpectedCharacters as e:
            if errors == MAX_LEXICAL_ERRORS:
                break
            errors += 1
            text = state.text.text
            pos = state.line_ctr.char_pos
            diagnostics.append(_lexical_error(text, pos, e.line, e.column, path))
            if text[pos] == '"':
                # The repair rewrites the rest of the line; the position (and so every line and
                # column) stays, and lexing resumes at the quote.
                state = LexerState(TextSlice.cast_from(_repair(text, pos)), state.line_ctr)
            else:
                # As if it were a space: step over it (it is never a newline, which lexes).
                state.line_ctr.feed(text[pos], test_newline=False)
    diagnostics.append(
        Diagnostic(
            "E004",
            Severity.ERROR,
            f"too many invalid characters (more than {MAX_LEXICAL_ERRORS}); stopped reading",
            None,
            "is this a scenario (.atc) file?",
        )
    )
    return []


def _repair(text: str, pos: int) -> str:
    """Make the bad character at ``pos`` harmless so lexing can go on, keeping every column."""
    if text[pos] != '"':
        return text[:pos] + " " + text[pos + 1 :]
    # An unterminated title: close it before the line's last '{' when there is room for the
    # quote (`scenario "Head-on {` becomes `scenario "Head-on"{`), else drop the rest of the line.
    newline = text.find("\n", pos)
    end = newline if newline != -1 else len(text)
    brace = text.rfind("{", pos, end)
    if brace > pos + 1 and text[brace - 1] == " ":
        return text[: brace - 1] + '"' + text[brace:]
    return text[:pos] + " " * (end - pos) + text[end:]


_LOOKALIKES = {
    "−": "-",
    "–": "-",
    "—": "-",
    "“": '"',
    "”": '"',
    "×": "x",
    "‘": "'",
    "’": "'",
    "\u00a0": "a plain space",
}


def _lexical_error(text: str, pos: int, line: int, column: int, path: str) -> Diagnostic:
    char = text[pos]
    if char == '"':
        end = text.find("\n", pos)
        width = (end if end != -1 else len(text)) - pos
        return Diagnostic(
            "E004",
            Severity.ERROR,
            "unterminated string: a title must end with '\"' on the same line",
            Span.point(path, line, column, width),
            'close the title with a \'"\', e.g. scenario "Head-on conflict" { … }',
        )
    shown = repr(char) if char.isprintable() and not char.isspace() else f"U+{ord(char):04X}"
    if char in _LOOKALIKES:
        hint = f"replace it with {_LOOKALIKES[char]!r}"
    elif char == "/":
        hint = "'/' only appears inside units: m/s, km/h, deg/s, rad/s, m/s2"
    elif char == "'":
        hint = 'titles are written in double quotes: "…"'
    else:
        hint = (
            "remove it: the language uses names ([A-Za-z_][A-Za-z0-9_-]*), numbers, units, "
            "'{ } ( ) , ; ..', '±' and '#' comments"
        )
    return Diagnostic(
        "E004",
        Severity.ERROR,
        f"unexpected character {shown}",
        Span.point(path, line, column),
        hint,
    )


# --- splitting into blocks ---------------------------------------------------------------------


def _is_block_start(tokens: Sequence[Token], i: int) -> bool:
    """``KIND NAME {``, ``KIND NAME extends``, ``scenario "…" {`` or ``scenario {``."""
    tok = tokens[i]
    if tok.type != "NAME" or str(tok) not in BLOCK_KINDS:
        return False
    nxt = tokens[i + 1] if i + 1 < len(tokens) else None
    if nxt is None:
        return False
    if str(tok) == "scenario" and nxt.type == "LBRACE":
        return True
    after = tokens[i + 2] if i + 2 < len(tokens) else None
    return (
        nxt.type in ("NAME", "STRING") and after is not None and after.type in ("LBRACE", "EXTENDS")
    )


def _virtual(type_: str, value: str, after: Token) -> Token:
    """A token the parser pretends to have seen right after ``after`` (error recovery)."""
    return Token(
        type_,
        value,
        start_pos=after.end_pos,
        line=after.end_line,
        column=after.end_column,
        end_line=after.end_line,
        end_column=(after.end_column or 1) + 1,
        end_pos=after.end_pos,
    )


def _describe(tok: Token) -> str:
    if tok.type == "$END":
        return "the end of the file"
    if tok.type == "NUMBER":
        return f"number {tok}"
    if tok.type == "UNIT":
        return f"unit '{tok}'"
    if tok.type == "STRING":
        return f"title {tok}"
    return f"'{tok}'"


def _split_blocks(tokens: Sequence[Token], path: str, diagnostics: Capped) -> Iterator[list[Token]]:
    n = len(tokens)
    i = 0
    while i < n:
        tok = tokens[i]
        if tok.type == "SEMI":
            i += 1
            continue
        if tok.type == "RBRACE":
            diagnostics.append(
                Diagnostic(
                    "E003",
                    Severity.ERROR,
                    "unmatched '}': there is no open block to close",
                    _span(tok, path),
                    "remove this '}', or add the '{' it was meant to close",
                )
            )
            i += 1
            continue
        starts_block = tok.type == "NAME" and (
            str(tok) in BLOCK_KINDS or _looks_like_block(tokens, i)
        )
        if not starts_block:
            diagnostics.append(_expected_block(tok, path))
            i += 1
            while i < n and not _is_block_start(tokens, i):
                i += 1
            continue
        # The header: KIND, then a name or a title, then optionally `extends NAME`.
        j = i + 1
        if j < n and tokens[j].type in ("NAME", "STRING"):
            j += 1
        if j < n and tokens[j].type == "EXTENDS":
            j += 2 if j + 1 < n and tokens[j + 1].type == "NAME" else 1
        if j >= n or tokens[j].type != "LBRACE":
            found = tokens[j] if j < n else None
            header = " ".join(str(t) for t in tokens[i:j][:2])
            diagnostics.append(
                Diagnostic(
                    "E005",
                    Severity.ERROR,
                    f"expected '{{' after '{header}', found "
                    + (_describe(found) if found is not None else "the end of the file"),
                    _span(found if found is not None else tokens[j - 1], path),
                    "did you mean 'extends'?"
                    if found is not None
                    and found.type == "NAME"
                    and did_you_mean(str(found), ["extends"])
                    else f"a block is written KIND NAME {{ settings }}, e.g. "
                    f"{BLOCK_EXAMPLES.get(str(tok), BLOCK_EXAMPLES['aircraft'])}",
                )
            )
            i = j
            while i < n and not _is_block_start(tokens, i):
                i += 1
            continue
        stack: list[Token] = []
        k = j
        closed = False
        while k < n:
            t = tokens[k]
            if t.type == "LBRACE":
                stack.append(t)
            elif t.type == "RBRACE":
                stack.pop()
                if not stack:
                    closed = True
                    break
            elif _is_block_start(tokens, k):
                break
            k += 1
        if closed:
            yield list(tokens[i : k + 1])
            i = k + 1
            continue
        # Unclosed: the block ends where the next one begins (or at the end of the file).
        unclosed = stack[-1]
        owner = " ".join(str(t) for t in tokens[i:j][:2])
        where = (
            f"before line {tokens[k].line} where '{tokens[k]} {tokens[k + 1]}' begins"
            if k < n
            else "at the end of the file"
        )
        diagnostics.append(
            Diagnostic(
                "E002",
                Severity.ERROR,
                f"unclosed '{{' in {owner}: expected '}}' {where}",
                _span(unclosed, path),
                f"add '}}' to close the block {where}",
            )
        )
        chunk = list(tokens[i:k])
        for _ in stack:
            chunk.append(_virtual("RBRACE", "}", chunk[-1]))
        yield chunk
        i = k


def _too_deep(chunk: Sequence[Token], path: str) -> Diagnostic | None:
    depth = 0
    for t in chunk:
        if t.type == "LBRACE":
            depth += 1
            if depth > MAX_NESTING:
                return Diagnostic(
                    "E001",
                    Severity.ERROR,
                    f"'{{' nested more than {MAX_NESTING} deep in {chunk[0]} "
                    f"{chunk[1] if len(chunk) > 1 else ''}".rstrip(),
                    _span(t, path),
                    "settings blocks nest one level, e.g. layer L { weights { destination 1 } }",
                )
        elif t.type == "RBRACE":
            depth -= 1
    return None


def _looks_like_block(tokens: Sequence[Token], i: int) -> bool:
    """A NAME that starts something shaped like a block (``aircarft AC1 {``): parse it, so the
    compiler can say "unknown block kind … did you mean …"."""
    if tokens[i].type != "NAME":
        return False
    for j in range(i + 1, min(i + 4, len(tokens))):
        if tokens[j].type == "LBRACE":
            return True
        if tokens[j].type not in ("NAME", "STRING", "EXTENDS"):
            return False
    return False


def _expected_block(tok: Token, path: str) -> Diagnostic:
    return Diagnostic(
        "E001",
        Severity.ERROR,
        "expected a block (scenario, aircraft, forbidden, layer, controller, encounter, circle or "
        f"traffic), found {_describe(tok)}",
        _span(tok, path),
        "top-level blocks are written KIND NAME { settings }, e.g. " + BLOCK_EXAMPLES["aircraft"],
    )


def _mark_bogus_units(chunk: list[Token]) -> list[Token]:
    """``speed 250 mps``: a name on the number's line that is no setting and not followed by a
    value is a misspelt unit. Retag it UNIT so the compiler reports "expected a unit after 250"
    at the right place, instead of the parser failing somewhere after it."""
    out = list(chunk)
    for m in range(1, len(out) - 1):
        num, word = out[m], out[m + 1]
        if num.type != "NUMBER" or word.type != "NAME" or str(word) in ALL_KEYS:
            continue
        if word.line != num.line:
            continue
        after = out[m + 2] if m + 2 < len(out) else None
        if after is not None and after.type in _VALUE_START:
            continue
        # `250 mps accel`, `250 mps }`: a unit; `horizon 4 separaton on`: a misspelt setting.
        ends_setting = (
            after is None
            or after.type in ("RBRACE", "SEMI")
            or (after.type == "NAME" and str(after) in ALL_KEYS)
        )
        if not ends_setting and did_you_mean(str(word), UNITS) is None:
            continue
        out[m + 1] = Token.new_borrow_pos("UNIT", str(word), word)
    return out


# --- parsing one block -------------------------------------------------------------------------


_TERMINAL_WORDS = {
    "NAME": "a name",
    "NUMBER": "a number",
    "UNIT": "a unit",
    "STRING": 'a quoted title "…"',
    "LBRACE": "'{'",
    "RBRACE": "'}'",
    "LPAR": "'('",
    "RPAR": "')'",
    "COMMA": "','",
    "SEMI": "';'",
    "DOTDOT": "'..'",
    "PLUSMINUS": "'±'",
    "EXTENDS": "'extends'",
    "$END": "the end of the block",
}


def _expected_phrase(expected: set[str], prev: Token | None, block_kind: str) -> tuple[str, str]:
    """What was expected, in words, and a hint."""
    expected = {e for e in expected if e != "SEMI"}
    if {"NUMBER", "LPAR", "PLUSMINUS"} <= expected and prev is not None and prev.type == "NAME":
        key = str(prev)
        example = _example_for(key, block_kind)
        hint = f"write a value, e.g. {example}" if example else "write a value or a { block }"
        return f"a value after '{key}'", hint
    if "RBRACE" in expected and "NAME" in expected:
        if "UNIT" in expected and prev is not None and prev.type == "NUMBER":
            dim_hint = "e.g. m/s, km or deg"
            return f"a unit ({dim_hint}), a setting or '}}' after {prev}", (
                "settings are written `key value`, e.g. speed 250 m/s"
            )
        return "a setting or '}'", "settings are written `key value` or `key { … }`"
    if expected == {"NUMBER"} or expected == {"NUMBER", "PLUSMINUS"}:
        return "a number", "ranges are written LOW .. HIGH UNIT or ±X UNIT; vectors (x, y) UNIT"
    words = sorted(_TERMINAL_WORDS.get(e, e.lower()) for e in expected)
    if len(words) > 1:
        phrase = ", ".join(words[:-1]) + " or " + words[-1]
    else:
        phrase = words[0] if words else "something else"
    return phrase, "check the syntax near here: blocks are KIND NAME { … }, settings `key value`"


def _example_for(key: str, block_kind: str) -> str | None:
    schema = SCHEMAS.get(block_kind, {})
    if key in schema:
        return schema[key].example
    for s in SCHEMAS.values():
        if key in s:
            return s[key].example
    return None


def _parse_block(chunk: list[Token], path: str) -> tuple[ast.Block | None, Diagnostic | None]:
    parser = _lark().parse_interactive("")
    prev: Token | None = None
    before: Token | None = None
    kind = str(chunk[0])
    try:
        for tok in chunk:
            parser.feed_token(tok)
            before, prev = prev, tok
        tree = parser.feed_eof(chunk[-1])  # type: ignore[no-untyped-call]
    except UnexpectedToken as e:
        return None, _syntax_error(e, prev, before, kind, path)
    except UnexpectedInput as e:  # pragma: no cover - the basic lexer ran already
        return None, Diagnostic("E001", Severity.ERROR, str(e).splitlines()[0], None, None)
    block_tree = tree.children[0] if isinstance(tree, Tree) else tree
    assert isinstance(block_tree, Tree)
    return _Build(path).block(block_tree), None


def _syntax_error(
    e: UnexpectedToken, prev: Token | None, before: Token | None, kind: str, path: str
) -> Diagnostic:
    tok: Token = e.token
    accepts = e.interactive_parser.accepts() if e.interactive_parser else e.expected  # type: ignore[no-untyped-call]
    expected = {str(name) for name in accepts}
    phrase, hint = _expected_phrase(expected, prev, kind)
    if (
        prev is not None
        and before is not None
        and prev.type == "NAME"
        and before.type == "NAME"
        and str(before) in ALL_KEYS
        and str(prev) in ALL_KEYS
    ):
        # `horizon` on a line of its own: the next setting's name was taken as its value.
        example = _example_for(str(before), kind)
        return Diagnostic(
            "E001",
            Severity.ERROR,
            f"expected a value after '{before}', found the setting '{prev}'",
            _span(prev, path),
            f"write a value, e.g. {example}" if example else "write a value",
        )
    if tok.type == "$END" or tok.line is None:
        span = _span(prev, path) if prev is not None else None
        found = "the end of the block"
    else:
        span = _span(tok, path)
        found = _describe(tok)
    if tok.type == "UNIT" and prev is not None and prev.type == "NAME" and "NAME" in expected:
        hint = f"'{tok}' is a unit word, and unit words cannot be names"
    guess = did_you_mean(str(tok), UNITS) if tok.type == "NAME" and "UNIT" in expected else None
    if guess:
        hint = f"did you mean the unit '{guess}'?"
    return Diagnostic("E001", Severity.ERROR, f"expected {phrase}, found {found}", span, hint)


# --- tree → ast --------------------------------------------------------------------------------


class _Build:
    def __init__(self, path: str) -> None:
        self.path = path

    def span(self, tok: Token) -> Span:
        return _span(tok, self.path)

    def block(self, tree: Tree[Token]) -> ast.Block:
        kind_tok, header, body_tree = tree.children
        assert isinstance(kind_tok, Token) and isinstance(body_tree, Tree)
        name = name_span = title = extends = extends_span = None
        if isinstance(header, Tree):
            if header.data == "title":
                tok = header.children[0]
                assert isinstance(tok, Token)
                title = _unquote(str(tok))
                name_span = self.span(tok)
            else:
                name_tok, _ext, ext_name = header.children
                assert isinstance(name_tok, Token)
                name, name_span = str(name_tok), self.span(name_tok)
                if isinstance(ext_name, Token):
                    extends, extends_span = str(ext_name), self.span(ext_name)
        body = self.body(body_tree)
        return ast.Block(
            kind=str(kind_tok),
            kind_span=self.span(kind_tok),
            name=name,
            name_span=name_span,
            title=title,
            extends=extends,
            extends_span=extends_span,
            body=body,
            span=ast.join(self.span(kind_tok), body.span),
        )

    def body(self, tree: Tree[Token]) -> ast.Body:
        first, last = tree.children[0], tree.children[-1]
        assert isinstance(first, Token) and isinstance(last, Token)
        settings = tuple(self.setting(child) for child in tree.children if isinstance(child, Tree))
        return ast.Body(settings, ast.join(self.span(first), self.span(last)))

    def setting(self, tree: Tree[Token]) -> ast.Setting:
        key_tok, value_tree = tree.children
        assert isinstance(key_tok, Token) and isinstance(value_tree, Tree)
        key_span = self.span(key_tok)
        value: ast.Value | ast.Body
        value = self.body(value_tree) if tree.data == "block_setting" else self.value(value_tree)
        return ast.Setting(str(key_tok), key_span, value, ast.join(key_span, value.span))

    def number(self, num: Token, unit: Token | None) -> ast.Number:
        number_span = self.span(num)
        unit_span = self.span(unit) if unit is not None else None
        return ast.Number(
            value=float(str(num)),
            text=str(num),
            unit=str(unit) if unit is not None else None,
            span=ast.join(number_span, unit_span) if unit_span else number_span,
            number_span=number_span,
            unit_span=unit_span,
        )

    def value(self, tree: Tree[Token]) -> ast.Value:
        c = [child if isinstance(child, Token) else None for child in tree.children]
        if tree.data == "word":
            assert c[0] is not None
            return ast.Word(str(c[0]), self.span(c[0]))
        if tree.data == "quantity":
            assert c[0] is not None
            return self.number(c[0], c[1])
        if tree.data == "span_range":
            assert c[0] is not None and c[3] is not None
            low, high = self.number(c[0], c[1]), self.number(c[3], c[4])
            return ast.RangeValue(low, high, False, ast.join(low.span, high.span))
        if tree.data == "pm_range":
            sign, num, unit = c
            assert sign is not None and num is not None
            high = self.number(num, unit)
            low = ast.Number(
                -high.value, f"-{high.text}", high.unit, high.span, high.number_span, high.unit_span
            )
            return ast.RangeValue(low, high, True, ast.join(self.span(sign), high.span))
        # vector: ( x [u] , y [u] ) [u]
        lpar, xn, xu, _comma, yn, yu, rpar, unit = c
        assert lpar is not None and xn is not None and yn is not None and rpar is not None
        end = self.span(unit) if unit is not None else self.span(rpar)
        return ast.Vector(
            self.number(xn, xu),
            self.number(yn, yu),
            str(unit) if unit is not None else None,
            self.span(unit) if unit is not None else None,
            ast.join(self.span(lpar), end),
        )


def _unquote(text: str) -> str:
    inner = text[1:-1]
    return inner.replace('\\"', '"').replace("\\\\", "\\")
