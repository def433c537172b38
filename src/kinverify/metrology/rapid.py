"""Reading and writing ABB RAPID data: robtarget, wobjdata and tooldata declarations.

Read: ``CONST``, ``PERS`` and ``VAR`` declarations (with ``LOCAL`` or ``TASK`` before them,
arrays of one to three dimensions ``{n}``, ``{n, m}``, ``{MAX_BUF}``, comments ``!``, line
breaks anywhere inside, strings holding ``;`` or ``!``, scientific notation such as the
``9E+09`` of unused external axes), and the instructions that say which tool and ``\\WObj``
each robtarget was taught with: ``MoveL/J/C`` and their ``DO``, ``AO``, ``GO`` and ``Sync``
variants, ``TriggL/J/C``, ``SearchL/C``, with switches such as ``\\Conc`` anywhere.
A number that overflows (``1E999``) and brackets nested deeper than any RAPID data
(:data:`MAX_NESTING`) are refused. Positions are mm; orientations are
RAPID quaternions ``[q1, q2, q3, q4]``, q1 the scalar part (converted only in
:mod:`kinverify.rotations`). A declaration without a value (``VAR robtarget p;``) has nothing to
read: it is listed in :attr:`RapidModule.uninitialized`, never silently dropped.

Write: ``tooldata`` and ``wobjdata`` declarations that a user pastes into the controller.

Malformed text is refused with :class:`RapidSyntaxError`: the line and what was expected.
"""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from .._io import read_input
from ..errors import KinverifyError, RapidSyntaxError
from ..rotations import QUATERNION_NORM_TOLERANCE, rotation_from_rapid_quaternion

__all__ = [
    "RapidModule",
    "RapidSyntaxError",
    "RobTarget",
    "ToolData",
    "WobjData",
    "load_rapid",
    "parse_rapid",
    "rapid_module",
    "tooldata_declaration",
    "wobjdata_declaration",
]


@dataclasses.dataclass(frozen=True)
class RobTarget:
    """A robtarget: the TCP's pose in its work object (or the flange's, when taught with tool0).

    Attributes
    ----------
    name : str
        Declared name (``name{i}`` for array elements, 1-based like RAPID).
    storage : str
        ``CONST``, ``PERS`` or ``VAR``.
    trans : ndarray, shape (3,)
        Position, mm.
    rot : ndarray, shape (4,)
        RAPID quaternion [q1, q2, q3, q4], q1 scalar, normalized.
    robconf : ndarray, shape (4,)
    extax : ndarray, shape (6,)
        External axes (9E+09 where unused).
    line : int
    tool, wobj : str or None
        The tool and \\WObj of the first Move instruction that uses it, if any.
    """

    name: str
    storage: str
    trans: NDArray[np.float64]
    rot: NDArray[np.float64]
    robconf: NDArray[np.float64]
    extax: NDArray[np.float64]
    line: int
    tool: str | None = None
    wobj: str | None = None

    @property
    def rotation(self) -> Rotation:
        """The orientation as a scipy Rotation (converted from RAPID's scalar-first order)."""
        return rotation_from_rapid_quaternion(self.rot)


@dataclasses.dataclass(frozen=True)
class WobjData:
    """A work object: user frame and object frame, each a position (mm) and RAPID quaternion."""

    name: str
    storage: str
    robhold: bool
    ufprog: bool
    ufmec: str
    uframe_trans: NDArray[np.float64]
    uframe_rot: NDArray[np.float64]
    oframe_trans: NDArray[np.float64]
    oframe_rot: NDArray[np.float64]
    line: int

    def object2world(self) -> NDArray[np.float64]:
        """4x4 transform of object-frame coordinates to world: uframe composed with oframe."""
        from ..rotations import transform_from

        user2world = transform_from(rotation_from_rapid_quaternion(self.uframe_rot),
                                    self.uframe_trans)
        object2user = transform_from(rotation_from_rapid_quaternion(self.oframe_rot),
                                     self.oframe_trans)
        return user2world @ object2user


@dataclasses.dataclass(frozen=True)
class ToolData:
    """A tool: its TCP frame in the flange frame (mm, RAPID quaternion) and its load."""

    name: str
    storage: str
    robhold: bool
    tframe_trans: NDArray[np.float64]
    tframe_rot: NDArray[np.float64]
    mass: float
    cog: NDArray[np.float64]
    aom: NDArray[np.float64]
    inertia: NDArray[np.float64]
    line: int


@dataclasses.dataclass(frozen=True)
class RapidModule:
    """Everything read from one RAPID text, in declaration order."""

    source: str
    robtargets: tuple[RobTarget, ...]
    wobjs: tuple[WobjData, ...]
    tools: tuple[ToolData, ...]
    uninitialized: tuple[tuple[str, str, int], ...]  # (type, name, line)
    modules: tuple[str, ...] = ()   # the MODULE ... ENDMODULE blocks' names, in order

    def robtarget(self, name: str) -> RobTarget:
        """The robtarget declared as ``name`` (case-insensitive, as RAPID)."""
        for r in self.robtargets:
            if r.name.lower() == name.lower():
                return r
        raise KinverifyError(f"{self.source}: no robtarget named '{name}' (found: "
                             f"{', '.join(r.name for r in self.robtargets) or 'none'})")


# ------------------------------------------------------------------ lexing
_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")
_DECL = re.compile(
    r"\b(?:(?:LOCAL|TASK)\s+)?(CONST|PERS|VAR)\s+(robtarget|wobjdata|tooldata)\s+"
    r"([A-Za-z]\w*)\s*(\{[^}]*\})?\s*(:=\s*([^;]*))?;", re.IGNORECASE)
_MOVE = re.compile(r"\b(Move(?:L|J|C)(?:DO|AO|GO|Sync)?|Trigg(?:L|J|C)|Search(?:L|C))\b"
                   r"([^;]*);", re.IGNORECASE)
#: Per instruction: the positional arguments that are robtargets it moves to, and the tool's.
_MOVE_ARGS = {"MOVEL": ((0,), 3), "MOVEJ": ((0,), 3), "MOVEC": ((0, 1), 4),
              "TRIGGL": ((0,), 4), "TRIGGJ": ((0,), 4), "TRIGGC": ((0, 1), 5),
              "SEARCHL": ((2,), 4), "SEARCHC": ((2, 3), 5)}
#: Deepest bracket nesting read (a robtarget array of three dimensions needs 5).
MAX_NESTING = 16


def _mask_strings(text: str) -> str:
    """The text with every character inside a string replaced by ``_`` (same length): the
    declarations' and instructions' ``;`` are found outside strings only."""
    out = list(text)
    in_str = False
    for i, ch in enumerate(text):
        if ch == '"':
            in_str = not in_str
        elif in_str and ch != "\n":
            out[i] = "_"
    return "".join(out)


def _strip_comments(text: str) -> str:
    """Remove ``!`` comments (outside strings), keeping every newline."""
    out = []
    for line in text.split("\n"):
        in_str = False
        for i, ch in enumerate(line):
            if ch == '"':
                in_str = not in_str
            elif ch == "!" and not in_str:
                line = line[:i]
                break
        out.append(line)
    return "\n".join(out)


class _Parser:
    """Recursive descent over one aggregate value, tracking lines for messages."""

    def __init__(self, text: str, offset: int, full: str, source: str, what: str) -> None:
        self.text, self.pos, self.base, self.full = text, 0, offset, full
        self.source, self.what = source, what

    def line(self) -> int:
        return self.full.count("\n", 0, self.base + self.pos) + 1

    def fail(self, expected: str) -> RapidSyntaxError:
        near = self.text[self.pos:self.pos + 20].strip() or "end of declaration"
        return RapidSyntaxError(f"{self.what}: expected {expected}, found '{near}'",
                                source=self.source, line=self.line())

    def skip(self) -> None:
        while self.pos < len(self.text) and self.text[self.pos].isspace():
            self.pos += 1

    def value(self, depth: int = 0) -> Any:
        self.skip()
        if self.pos >= len(self.text):
            raise self.fail("a value")
        ch = self.text[self.pos]
        if ch == "[":
            if depth >= MAX_NESTING:
                raise self.fail(f"at most {MAX_NESTING} nested '['")
            self.pos += 1
            items: list[Any] = []
            self.skip()
            if self.text[self.pos:self.pos + 1] == "]":
                self.pos += 1
                return items
            while True:
                items.append(self.value(depth + 1))
                self.skip()
                nxt = self.text[self.pos:self.pos + 1]
                if nxt == ",":
                    self.pos += 1
                elif nxt == "]":
                    self.pos += 1
                    return items
                else:
                    raise self.fail("',' or ']'")
        if ch == '"':
            end = self.text.find('"', self.pos + 1)
            if end < 0:
                raise self.fail("a closing '\"'")
            s = self.text[self.pos + 1:end]
            self.pos = end + 1
            return s
        for word, val in (("TRUE", True), ("FALSE", False)):
            if self.text[self.pos:self.pos + len(word)].upper() == word:
                self.pos += len(word)
                return val
        m = _NUMBER.match(self.text, self.pos)
        if not m:
            raise self.fail("a number")
        number = float(m.group())
        if not np.isfinite(number):
            raise self.fail("a finite number (it overflows)")
        self.pos = m.end()
        return number

    def parse(self) -> Any:
        v = self.value()
        self.skip()
        if self.pos != len(self.text):
            raise self.fail("';' after the value")
        return v


# ------------------------------------------------------------------ structure checks
def _nums(v: Any, n: int, what: str, fail: Any) -> NDArray[np.float64]:
    if not (isinstance(v, list) and len(v) == n and all(isinstance(x, float) for x in v)):
        raise fail(f"{what} as [{n} numbers]", v)
    return np.array(v, dtype=np.float64)


def _quat(v: Any, what: str, fail: Any) -> NDArray[np.float64]:
    q = _nums(v, 4, f"{what} [q1, q2, q3, q4]", fail)
    norm = float(np.linalg.norm(q))
    if abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE:
        raise fail(f"{what} as a unit quaternion (norm {norm:.6f})", v)
    return q / norm


def _bool(v: Any, what: str, fail: Any) -> bool:
    if not isinstance(v, bool):
        raise fail(f"{what} as TRUE or FALSE", v)
    return v


def _pose(v: Any, what: str, fail: Any) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    if not (isinstance(v, list) and len(v) == 2):
        raise fail(f"{what} as [[x, y, z], [q1, q2, q3, q4]]", v)
    return _nums(v[0], 3, f"{what} position", fail), _quat(v[1], f"{what} orientation", fail)


def _robtarget(v: Any, name: str, storage: str, line: int, fail: Any) -> RobTarget:
    if not (isinstance(v, list) and len(v) == 4):
        raise fail("robtarget as [[x, y, z], [q1, q2, q3, q4], [cf1, cf4, cf6, cfx], "
                   "[eax_a, ..., eax_f]]", v)
    trans = _nums(v[0], 3, "position [x, y, z]", fail)
    rot = _quat(v[1], "orientation", fail)
    conf = _nums(v[2], 4, "robconf [cf1, cf4, cf6, cfx]", fail)
    extax = _nums(v[3], 6, "extax [eax_a, ..., eax_f]", fail)
    return RobTarget(name, storage, trans, rot, conf, extax, line)


def _wobj(v: Any, name: str, storage: str, line: int, fail: Any) -> WobjData:
    if not (isinstance(v, list) and len(v) == 5):
        raise fail("wobjdata as [robhold, ufprog, \"ufmec\", uframe, oframe]", v)
    if not isinstance(v[2], str):
        raise fail("ufmec as a string", v[2])
    ut, ur = _pose(v[3], "uframe", fail)
    ot, orr = _pose(v[4], "oframe", fail)
    return WobjData(name, storage, _bool(v[0], "robhold", fail), _bool(v[1], "ufprog", fail),
                    v[2], ut, ur, ot, orr, line)


def _tool(v: Any, name: str, storage: str, line: int, fail: Any) -> ToolData:
    if not (isinstance(v, list) and len(v) == 3):
        raise fail("tooldata as [robhold, tframe, tload]", v)
    tt, tr = _pose(v[1], "tframe", fail)
    load = v[2]
    if not (isinstance(load, list) and len(load) == 6 and isinstance(load[0], float)):
        raise fail("tload as [mass, [cx, cy, cz], [q1, q2, q3, q4], ix, iy, iz]", load)
    inertia = _nums(load[3:], 3, "inertia ix, iy, iz", fail)
    return ToolData(name, storage, _bool(v[0], "robhold", fail), tt, tr, float(load[0]),
                    _nums(load[1], 3, "cog [cx, cy, cz]", fail),
                    _quat(load[2], "aom", fail), inertia, line)


def _split_args(s: str) -> list[str]:
    depth = 0
    cur: list[str] = []
    out: list[str] = []
    for ch in s:
        if ch in "[({":
            depth += 1
        elif ch in "])}":
            depth -= 1
        if ch == "," and depth == 0:
            out.append("".join(cur))
            cur = []
        else:
            cur.append(ch)
    out.append("".join(cur))
    return [a.strip() for a in out]


def _move_contexts(text: str, masked: str) -> dict[str, tuple[str | None, str | None]]:
    """robtarget name -> (tool, wobj) of the first instruction that moves to it."""
    uses: dict[str, tuple[str | None, str | None]] = {}
    for m in _MOVE.finditer(masked):
        instr, args = m.group(1).upper(), text[m.start(2):m.end(2)]
        base = re.sub(r"(DO|AO|GO|SYNC)$", "", instr) if instr.startswith("MOVE") else instr
        points, tool_at = _MOVE_ARGS[base]
        wobj = re.search(r"\\WObj\s*:=\s*([A-Za-z]\w*)", args, re.IGNORECASE)
        # positional arguments: switches (\Conc) and optional ones (\V:=1000) removed, and an
        # argument that was only a switch dropped
        plain = [re.sub(r"\\\w+(\s*:=\s*[^\\,]*)?", "", a).strip() for a in _split_args(args)]
        plain = [a for a in plain if a]
        if len(plain) <= tool_at:
            continue
        tool = plain[tool_at] or None
        for k in points:
            target = re.sub(r"\s+", "", plain[k])
            if re.fullmatch(r"[A-Za-z]\w*(\{[\w,]+\})?", target):
                uses.setdefault(target.lower(), (tool, wobj.group(1) if wobj else None))
    return uses


def _array_elements(name: str, dims: str, value: Any, fail: Any) -> list[tuple[str, Any]]:
    """The elements of an array declaration ``name{dims} := value``, named as RAPID indexes
    them (``grid{1,2}``), 1-based; a dimension given by a constant's name is read from the
    value's shape."""
    sizes: list[int | None] = []
    for d in dims.strip("{} \t\n").split(","):
        d = d.strip()
        if re.fullmatch(r"\d+", d):
            sizes.append(int(d))
        elif re.fullmatch(r"[A-Za-z]\w*", d):
            sizes.append(None)
        else:
            raise fail("array dimensions as whole numbers or constants' names", d)
    if not 1 <= len(sizes) <= 3:
        raise fail("an array of one to three dimensions", dims)
    out: list[tuple[str, Any]] = []

    def walk(v: Any, level: int, index: tuple[int, ...]) -> None:
        if level == len(sizes):
            out.append((f"{name}{{{','.join(str(i) for i in index)}}}", v))
            return
        want = sizes[level]
        if not isinstance(v, list) or (want is not None and len(v) != want):
            raise fail(f"an array of {want if want is not None else 'n'} values at dimension "
                       f"{level + 1}", v)
        for i, item in enumerate(v):
            walk(item, level + 1, (*index, i + 1))

    walk(value, 0, ())
    return out


def parse_rapid(text: str, source: str = "<text>") -> RapidModule:
    """Read the robtarget, wobjdata and tooldata declarations of RAPID text.

    Raises
    ------
    RapidSyntaxError
        With the line and what was expected.
    """
    clean = _strip_comments(text)
    masked = _mask_strings(clean)
    robtargets: list[RobTarget] = []
    wobjs: list[WobjData] = []
    tools: list[ToolData] = []
    uninit: list[tuple[str, str, int]] = []
    contexts = _move_contexts(clean, masked)
    for m in _DECL.finditer(masked):
        storage, kind, name = m.group(1).upper(), m.group(2).lower(), m.group(3)
        line = clean.count("\n", 0, m.start()) + 1
        if m.group(5) is None:
            uninit.append((kind, name + re.sub(r"\s+", "", m.group(4) or ""), line))
            continue
        body_offset = m.start(6)
        parser = _Parser(clean[m.start(6):m.end(6)], body_offset, clean, source,
                         f"{kind} {name}")
        value = parser.parse()
        vline = clean.count("\n", 0, body_offset) + 1

        def fail(expected: str, got: Any, _line: int = vline,
                 _what: str = f"{kind} {name}") -> RapidSyntaxError:
            shown = repr(got) if not isinstance(got, list) else f"{len(got)} item(s)"
            return RapidSyntaxError(f"{_what}: expected {expected}, got {shown}",
                                    source=source, line=_line)

        # an array: nested lists, one level per dimension
        elements = (_array_elements(name, m.group(4), value, fail) if m.group(4) else
                    [(name, value)])
        for ename, v in elements:
            if kind == "robtarget":
                r = _robtarget(v, ename, storage, line, fail)
                tool, wobj = contexts.get(ename.lower(), (None, None))
                robtargets.append(dataclasses.replace(r, tool=tool, wobj=wobj))
            elif kind == "wobjdata":
                wobjs.append(_wobj(v, ename, storage, line, fail))
            else:
                tools.append(_tool(v, ename, storage, line, fail))
    if not (robtargets or wobjs or tools or uninit) and re.search(
            r"\b(robtarget|wobjdata|tooldata)\b", masked, re.IGNORECASE):
        first = re.search(r"\b(robtarget|wobjdata|tooldata)\b", masked, re.IGNORECASE)
        assert first is not None
        raise RapidSyntaxError(f"a declaration 'CONST|PERS|VAR {first.group(1)} name := "
                               "[...];' (is the ';' missing?)", source=source,
                               line=clean.count("\n", 0, first.start()) + 1)
    opened = [(m.group(1), masked.count("\n", 0, m.start()) + 1)
              for m in re.finditer(r"^[ \t]*MODULE[ \t]+([A-Za-z]\w*)", masked,
                                   re.IGNORECASE | re.MULTILINE)]
    closed = len(re.findall(r"^[ \t]*ENDMODULE\b", masked, re.IGNORECASE | re.MULTILINE))
    if len(opened) != closed:
        raise RapidSyntaxError(f"{len(opened)} MODULE line(s) and {closed} ENDMODULE: a module "
                               "is 'MODULE name ... ENDMODULE'", source=source,
                               line=opened[-1][1] if opened else 1)
    return RapidModule(source, tuple(robtargets), tuple(wobjs), tools=tuple(tools),
                       uninitialized=tuple(uninit), modules=tuple(n for n, _ in opened))


def load_rapid(path: str | Path) -> RapidModule:
    """Read a RAPID module file (.mod, .modx, .sys, .prg or any text)."""
    p = Path(path)
    try:
        data = read_input(p)
    except OSError as e:
        raise KinverifyError(f"{p}: cannot read: {e.strerror}") from None
    if b"\x00" in data[:65536]:
        raise RapidSyntaxError("not a RAPID text file (it holds NUL bytes: binary, or "
                               "UTF-16/32 text); save it as UTF-8 or Latin-1", source=str(p),
                               line=data[:data.index(b"\x00")].count(b"\n") + 1)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        text = data.decode("latin-1")   # the controller's own encoding
    return parse_rapid(text, str(p))


# ------------------------------------------------------------------ writing
def _f(v: float, digits: int) -> str:
    s = f"{v:.{digits}f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def _vec(v: Any, digits: int) -> str:
    return "[" + ",".join(_f(float(x), digits) for x in v) + "]"


def _check_name(name: str) -> None:
    if not re.fullmatch(r"[A-Za-z]\w{0,31}", name):
        from ..errors import InvalidInputError

        raise InvalidInputError(f"'{name}' is not a RAPID identifier (a letter, then letters, "
                                "digits or '_', at most 32 characters)", name="name")


def rapid_module(path: str | Path, declarations: list[str], comment: str) -> str:
    """A RAPID module holding ``declarations``, as a controller loads it::

        MODULE <name>
          ! <comment>
          PERS tooldata ...;
        ENDMODULE

    The module is named for the file (its stem, when that is a RAPID identifier, else
    ``kinverify_data``); a controller refuses a bare declaration as a module."""
    stem = Path(path).stem
    name = stem if re.fullmatch(r"[A-Za-z]\w{0,31}", stem) else "kinverify_data"
    body = "".join(f"  {d}\n" for d in declarations)
    return f"MODULE {name}\n  ! {comment}\n{body}ENDMODULE\n"


def tooldata_declaration(name: str, tcp: Any, rot: Any = (1.0, 0.0, 0.0, 0.0), *,
                         mass: float = 1.0, cog: Any = (0.0, 0.0, 0.0), robhold: bool = True,
                         storage: str = "PERS") -> str:
    """A ``tooldata`` declaration: TCP position (mm, flange frame), orientation (RAPID quaternion).

    The load (``mass`` in kg, ``cog`` in mm) is not measured by the TCP calibration: set it to the
    tool's real values (RAPID refuses a mass of 0 for a tool in use).
    """
    _check_name(name)
    return (f"{storage} tooldata {name}:=[{str(robhold).upper()},[{_vec(tcp, 6)},"
            f"{_vec(rot, 9)}],[{_f(mass, 6)},{_vec(cog, 6)},[1,0,0,0],0,0,0]];")


def wobjdata_declaration(name: str, uframe_trans: Any, uframe_rot: Any, *,
                         oframe_trans: Any = (0.0, 0.0, 0.0),
                         oframe_rot: Any = (1.0, 0.0, 0.0, 0.0), robhold: bool = False,
                         ufprog: bool = True, ufmec: str = "", storage: str = "PERS") -> str:
    """A ``wobjdata`` declaration: user frame (mm, RAPID quaternion) in world; object frame."""
    _check_name(name)
    return (f"{storage} wobjdata {name}:=[{str(robhold).upper()},{str(ufprog).upper()},"
            f"\"{ufmec}\",[{_vec(uframe_trans, 6)},{_vec(uframe_rot, 9)}],"
            f"[{_vec(oframe_trans, 6)},{_vec(oframe_rot, 9)}]];")
