"""An executor of exactly the Structured Text subset that targets/st/printer.py emits, driven
by blark's parse tree (never by the step program, or a printer bug would hide in both).

Each FUNCTION_BLOCK or PROGRAM is compiled once from blark's tree into a Python function over
its variables, with the types' own arithmetic: REAL in float32 (numpy float32 scalars: every
+, -, *, / rounded to float32; SQRT, EXP, LN computed in float64 and rounded once to float32),
LREAL in float64, BOOL, DINT and DWORD as Python ints. Anything outside the subset (a node,
a function, a type mix the printer should never produce) stops compilation with its name.
LN or SQRT of a value outside their domain, a division by zero or an EXP that overflows stop
execution: some PLCs fault there, so the printed branches must keep them from happening.

blark's Earley parser takes about 10 ms per element of an ARRAY initialiser, so the test
bench's vectors (thousands of literals) are cut out before parsing, checked against IEC
61131-3's literal syntax here, and handed to the compiled program as its initial values. A
parse still takes seconds, so blark reads a canonical template of the source (its literals
numbered placeholders, without comments, on one line, its one real type written REAL),
which the blocks of other configurations and other real types share, and the result is
kept by content in the build cache of firmware_sim/runners/harness.py, for every process
that meets it.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import math
import os
import pickle
import re
import tempfile
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from functools import cache, lru_cache
from importlib.metadata import version
from pathlib import Path

import numpy as np
from blark import parse_source_code
from blark import transform as tf
from blark.parse import get_parser
from lark import Token

from codegen.io_contract import OUTPUT_NAMES
from firmware_sim.runners.harness import cache_dir

REAL_TYPES = {"REAL": np.float32, "LREAL": float}
INTEGER_TYPES = ("DINT", "DWORD", "WORD")
F32 = np.float32


class StError(Exception):
    """The source is outside the executed subset, or a step did what a PLC may fault on."""


@dataclass
class Variable:
    name: str  # lower case: ST identifiers are case-insensitive
    type: str  # REAL, LREAL, BOOL, DINT, DWORD, ARRAY, or a function block's name
    section: str  # input, output, var, temp, constant
    initial: object = None
    element_type: str = ""
    lower: int = 0
    unit: Unit | None = None  # the function block of an instance


@dataclass
class Unit:
    """A compiled FUNCTION_BLOCK or PROGRAM."""

    name: str
    kind: str
    variables: dict[str, Variable]
    run: Callable[[dict], None] = field(repr=False, default=None)
    source: str = field(repr=False, default="")

    def instance(self) -> dict:
        """A fresh instance: every variable at its initial value."""
        return {n: v.unit.instance() if v.unit is not None else
                list(v.initial) if isinstance(v.initial, list) else v.initial
                for n, v in self.variables.items()}


# --- parsing ------------------------------------------------------------------------------
_ARRAY = re.compile(r"(\w+) : ARRAY\[(-?\d+)\.\.(-?\d+)\] OF (\w+) := \[(.*?)\];", re.S)
_COMMENT = re.compile(r"\(\*.*?\*\)", re.S)
_REAL_LITERAL = re.compile(r"-?[0-9]+\.[0-9]+(E[+-]?[0-9]+)?")
_BIT_LITERAL = re.compile(r"16#[0-9A-F]+")
#: A typed real literal: its type prefix and its number (blark's tf.Real.value, sign and all).
_TYPED_REAL = re.compile(r"(?<![\w#])(L?REAL#)(-?[0-9]+\.[0-9]+(?:E[+-]?[0-9]+)?)", re.I)
#: What follows a placeholder's number in the template parse() hands blark: no literal of a
#: generated file ends so.
_PLACEHOLDER = ".0E-99999"
#: A real type's name as a word (ST's keywords, never an identifier).
_REAL_TYPE = re.compile(r"\bL?REAL\b")


@cache
def _parser():
    return get_parser()


@lru_cache(maxsize=128)
def parse(source: str) -> tuple[list, dict[str, list[str]]]:
    """blark's transformed items of `source`, and the cut-out array initialisers by name.
    Sources that differ only in the values of their typed real literals (a block's
    constants on another configuration, a mutant, a test bench's tolerances), in their
    layout and comments, or in their one real type have one parse: blark reads a canonical
    template with numbered placeholders, and each copy of its tree gets the source's own
    values and type back."""
    arrays: dict[str, list[str]] = {}

    def cut(match: re.Match) -> str:
        name, low, high, element_type, body = match.groups()
        elements = [e.strip() for e in _COMMENT.sub("", body).split(",")]
        literal = _BIT_LITERAL if element_type == "DWORD" else _REAL_LITERAL
        bad = [e for e in elements if not literal.fullmatch(e)]
        if bad or len(elements) != int(high) - int(low) + 1:
            raise StError(f"array {name}: {len(elements)} elements for [{low}..{high}], "
                          f"not literals of {element_type}: {bad[:3]}")
        arrays[name.lower()] = elements
        # the initial values are `arrays`' (_Compiler._declare): one element of the type
        # keeps the syntax
        first = "16#0" if element_type == "DWORD" else "0.0"
        return f"{name} : ARRAY[{low}..{high}] OF {element_type} := [{first}];"

    values: list[str] = []

    def placeholder(match: re.Match) -> str:
        values.append(match.group(2))
        return f"{match.group(1)}{len(values) - 1}{_PLACEHOLDER}"

    template = _TYPED_REAL.sub(placeholder, _ARRAY.sub(cut, source))
    canonical, lreal = _canonical(template)
    try:
        items = copy.deepcopy(_parse_template(canonical))
    except StError:  # the source's own text: its tree, or its error at its line and column
        items, lreal = copy.deepcopy(_parse_template(template)), False
    for node in _nodes(items):
        text = str(getattr(node, "value", ""))
        if isinstance(node, tf.Real) and text.endswith(_PLACEHOLDER):
            node.value = node.value.update(value=values[int(text.removesuffix(_PLACEHOLDER))])
        if lreal:
            for name, value in vars(node).items():
                if isinstance(value, Token) and value == "REAL":  # a type name: a keyword
                    setattr(node, name, value.update(value="LREAL"))
    return items, arrays


def _canonical(template: str) -> tuple[str, bool]:
    """`template` as far as blark's tree (less its comments and positions) depends on it:
    without comments, each run of whitespace one space, and LREAL written REAL where it is
    the only real type (then `lreal` is true, and the tree's type names are LREAL again).
    A block of another configuration whose statements differ only in their literals, their
    wrapping and their comments, and the same block in REAL or LREAL, share one parse.
    A text with a string, a line comment or a pragma is left as written."""
    text = _COMMENT.sub(" ", template)
    if any(mark in text for mark in ("'", '"', "//", "{")):
        return template, False
    text = " ".join(text.split())
    if set(_REAL_TYPE.findall(text)) == {"LREAL"}:
        return _REAL_TYPE.sub("REAL", text), True
    return text, False


def _nodes(tree: object) -> Iterator[object]:
    """Every node of blark's transformed `tree` (dataclasses, lists and tuples of them)."""
    stack = [tree]
    while stack:
        node = stack.pop()
        if isinstance(node, list | tuple):
            stack.extend(node)
        elif dataclasses.is_dataclass(node) and not isinstance(node, type):
            yield node
            stack.extend(getattr(node, f.name) for f in dataclasses.fields(node)
                         if f.name != "meta")


@lru_cache(maxsize=128)
def _parse_template(template: str) -> list:
    """blark's items of `template`, kept by content in the build cache of
    firmware_sim/runners/harness.py too, for every process that meets it (blark takes seconds for
    one function block)."""
    path = _parse_cache(template)
    try:
        kept = pickle.loads(path.read_bytes())
        if isinstance(kept, list):
            return kept
    except (OSError, EOFError, pickle.UnpicklingError, AttributeError, ImportError):
        pass  # not kept yet, or kept by another version: parsed again
    result = parse_source_code(template, parser=_parser())
    if result.exception is not None:
        raise StError(f"blark cannot parse the source: {result.exception}")
    items = result.transform().items
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=".", suffix=".tmp")
        with os.fdopen(handle, "wb") as out:
            pickle.dump(items, out, protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(temporary, path)  # whole or not at all for a process reading it
    except OSError:
        pass  # a cache that cannot be written costs time, nothing else
    return items


def _parse_cache(template: str) -> Path:
    """Where the parse of `template` is kept: named by it, this file (what it cuts out and
    how) and the versions of blark and lark (what their trees are)."""
    digest = hashlib.sha256()
    for part in (template, _THIS_FILE, version("blark"), version("lark")):
        digest.update(part.encode())
        digest.update(b"\0")
    return cache_dir() / "st" / f"parse_{digest.hexdigest()[:32]}.pickle"


#: This file as it was imported: the code that parses, even if the file changes on disk.
_THIS_FILE = Path(__file__).read_text()


# --- compilation --------------------------------------------------------------------------
_SECTIONS = {tf.InputDeclarations: "input", tf.OutputDeclarations: "output",
             tf.TemporaryVariableDeclarations: "temp"}


def _number(text: str, type_name: str) -> object:
    if type_name in REAL_TYPES:
        return REAL_TYPES[type_name](float(text))
    if text.startswith("16#"):
        return int(text[3:], 16)
    return int(text)


def _default(type_name: str) -> object:
    if type_name in REAL_TYPES:
        return REAL_TYPES[type_name](0.0)
    return False if type_name == "BOOL" else 0


class Library:
    """Compiled units by lower-case name; a PROGRAM may instantiate any block compiled before."""

    def __init__(self) -> None:
        self.units: dict[str, Unit] = {}

    def load(self, source: str) -> list[Unit]:
        items, arrays = parse(source)
        loaded = []
        for item in items:
            if isinstance(item, tf.FunctionBlock):
                kind = "FUNCTION_BLOCK"
            elif isinstance(item, tf.Program):
                kind = "PROGRAM"
            else:
                raise StError(f"the executor does not run {type(item).__name__}")
            unit = _Compiler(self, item, kind, arrays).compile()
            self.units[unit.name] = unit
            loaded.append(unit)
        return loaded


class _Compiler:
    def __init__(self, library: Library, item: object, kind: str,
                 arrays: dict[str, list[str]]) -> None:
        self.library, self.item, self.kind, self.arrays = library, item, kind, arrays
        self.variables: dict[str, Variable] = {}
        self.constants: dict[str, object] = {}
        self.lines: list[str] = []

    def compile(self) -> Unit:
        for block in self.item.declarations:
            section = _SECTIONS.get(type(block))
            if section is None and isinstance(block, tf.VariableDeclarations):
                section = "constant" if block.attrs is not None and "constant" in str(
                    block.attrs).lower() else "var"
            if section is None:
                raise StError(f"the executor does not know {type(block).__name__}")
            for declaration in block.items:
                self._declare(declaration, section)
        names = list(self.variables)
        body = self._statements(self.item.body.statements, 1)
        temps = [f"    v_{n} = {self._const(self.variables[n].initial)}"
                 for n in names if self.variables[n].section == "temp"]
        loads = [f"    v_{n} = v[{n!r}]" for n in names
                 if self.variables[n].section != "temp"]
        stores = [f"    v[{n!r}] = v_{n}" for n in names
                  if self.variables[n].section not in ("temp", "constant")]
        code = "\n".join(["def run(v):", *loads, *temps, *body, *stores, "    return None"])
        namespace = dict(self.constants, **_RUNTIME)
        exec(compile(code, f"<st {self.item.name}>", "exec"), namespace)
        return Unit(str(self.item.name).lower(), self.kind, self.variables, namespace["run"],
                    code)

    def _const(self, value: object) -> str:
        name = f"_k{len(self.constants)}"
        self.constants[name] = value
        return name

    def _declare(self, declaration: object, section: str) -> None:
        names = [str(d.variable.name).lower() for d in declaration.variables]
        init = declaration.init
        if isinstance(declaration, tf.ArrayVariableInitDeclaration):
            spec = init.spec
            (subrange,) = spec.subranges
            lower, upper = int(str(subrange.start)), int(str(subrange.stop))
            element_type = str(spec.type.type_name).upper()
            for name in names:
                texts = self.arrays.get(name)
                if texts is None:
                    raise StError(f"array {name} has no initial values")
                values = [_number(t, element_type) for t in texts]
                if len(values) != upper - lower + 1:
                    raise StError(f"array {name}: wrong number of initial values")
                self.variables[name] = Variable(name, "ARRAY", section, values, element_type,
                                                lower)
            return
        if not isinstance(declaration, tf.VariableOneInitDeclaration):
            raise StError(f"the executor does not know {type(declaration).__name__}")
        type_name = str(init.spec.type)
        upper_type = type_name.upper()
        if upper_type in (*REAL_TYPES, *INTEGER_TYPES, "BOOL"):
            initial = _default(upper_type)
            if init.value is not None:
                initial = self._literal_value(init.value, upper_type)
            for name in names:
                self.variables[name] = Variable(name, upper_type, section, initial)
            return
        unit = self.library.units.get(type_name.lower())
        if unit is None or unit.kind != "FUNCTION_BLOCK":
            raise StError(f"unknown type {type_name}")
        for name in names:
            self.variables[name] = Variable(name, unit.name, section, unit=unit)

    def _literal_value(self, node: object, type_name: str) -> object:
        if isinstance(node, tf.Boolean):
            return str(node.value).upper() == "TRUE"
        code, kind = self._expression(node, type_name)
        if kind not in (type_name, "ANY_INT"):
            raise StError(f"initial value {node} is not a {type_name}")
        return eval(code, dict(self.constants))  # a literal: no names

    # statements
    def _statements(self, statements: list, depth: int) -> list[str]:
        pad = "    " * depth
        lines: list[str] = []
        for statement in statements:
            if isinstance(statement, tf.AssignmentStatement):
                (target,) = statement.variables
                code, kind = self._target(target)
                value, value_kind = self._expression(statement.expression, kind)
                _check_assignable(kind, value_kind, statement)
                lines.append(f"{pad}{code} = {value}")
            elif isinstance(statement, tf.IfStatement):
                condition = self._condition(statement.if_expression)
                lines.append(f"{pad}if {condition}:")
                lines += self._block(statement.statements, depth + 1)
                for clause in statement.else_ifs:
                    lines.append(f"{pad}elif {self._condition(clause.if_expression)}:")
                    lines += self._block(clause.statements, depth + 1)
                if statement.else_clause is not None:
                    lines.append(f"{pad}else:")
                    lines += self._block(statement.else_clause.statements, depth + 1)
            elif isinstance(statement, tf.FunctionCallStatement):
                lines += self._call_block(statement, pad)
            else:
                raise StError(f"the executor does not run {type(statement).__name__}: "
                              f"{statement}")
        return lines

    def _block(self, statements: object, depth: int) -> list[str]:
        lines = self._statements(statements.statements if statements else [], depth)
        return lines or ["    " * depth + "pass"]

    def _condition(self, node: object) -> str:
        code, kind = self._expression(node, "BOOL")
        if kind != "BOOL":
            raise StError(f"condition {node} is not BOOL")
        return code

    def _call_block(self, statement: object, pad: str) -> list[str]:
        name = str(statement.name.name).lower()
        variable = self.variables.get(name)
        if variable is None or variable.unit is None:
            raise StError(f"{name} is not a function block instance")
        unit = variable.unit
        lines = []
        for parameter in statement.parameters:
            if parameter.name is None:
                raise StError(f"call of {name}: every input must be named")
            field_name = str(parameter.name.name).lower()
            target = unit.variables.get(field_name)
            if target is None or target.section != "input":
                raise StError(f"{unit.name} has no input {field_name}")
            value, kind = self._expression(parameter.value, target.type)
            _check_assignable(target.type, kind, statement)
            lines.append(f"{pad}v_{name}[{field_name!r}] = {value}")
        lines.append(f"{pad}{self._const(unit.run)}(v_{name})")
        return lines

    def _target(self, node: object) -> tuple[str, str]:
        if isinstance(node, tf.SimpleVariable):
            name = str(node.name).lower()
            variable = self.variables.get(name)
            if variable is None or variable.section == "constant" or variable.type == "ARRAY":
                raise StError(f"cannot assign to {node}")
            if variable.section == "input" and self.kind == "FUNCTION_BLOCK":
                raise StError(f"assignment to the input {name}")
            return f"v_{name}", variable.type
        raise StError(f"the executor does not assign to {type(node).__name__}: {node}")

    # expressions: (Python code, ST type); ANY_INT for an untyped integer literal
    def _expression(self, node: object, expected: str | None = None) -> tuple[str, str]:
        if isinstance(node, tf.Real):
            kind = str(node.type_name).upper() if node.type_name else expected
            if kind not in REAL_TYPES:
                raise StError(f"real literal {node} without a REAL or LREAL type")
            return self._const(REAL_TYPES[kind](float(str(node.value)))), kind
        if isinstance(node, tf.HexInteger | tf.BitString):  # before Integer: subclasses of it
            text = str(node.value)
            value = int(text, 16) if isinstance(node, tf.HexInteger) else int(text, 0)
            return self._const(value), "ANY_INT"
        if isinstance(node, tf.Integer):
            if node.type_name is not None:
                raise StError(f"typed integer literal {node}")
            return self._const(int(str(node.value))), "ANY_INT"
        if isinstance(node, tf.Boolean):
            return ("True" if str(node.value).upper() == "TRUE" else "False"), "BOOL"
        if isinstance(node, tf.SimpleVariable):
            name = str(node.name).lower()
            variable = self.variables.get(name)
            if variable is None or variable.type == "ARRAY" or variable.unit is not None:
                raise StError(f"unknown variable {node}")
            return f"v_{name}", variable.type
        if isinstance(node, tf.MultiElementVariable):
            return self._element(node)
        if isinstance(node, tf.ParenthesizedExpression):
            code, kind = self._expression(node.expr, expected)
            return f"({code})", kind
        if isinstance(node, tf.UnaryOperation):
            op = str(node.op).upper()
            code, kind = self._expression(node.expr, expected)
            if op == "-" and kind in REAL_TYPES:
                return f"(-{code})", kind
            if op == "NOT" and kind == "BOOL":
                return f"(not {code})", kind
            raise StError(f"unary {op} on {kind}: {node}")
        if isinstance(node, tf.BinaryOperation):
            return self._binary(node, expected)
        if isinstance(node, tf.FunctionCall):
            return self._function(node, expected)
        raise StError(f"the executor does not evaluate {type(node).__name__}: {node}")

    def _element(self, node: object) -> tuple[str, str]:
        base = str(node.name.name).lower()
        variable = self.variables.get(base)
        (element,) = node.elements
        if isinstance(element, tf.FieldSelector) and variable is not None \
                and variable.unit is not None:
            field_name = str(element.field.name).lower()
            target = variable.unit.variables.get(field_name)
            if target is None or target.section not in ("input", "output"):
                raise StError(f"{variable.unit.name} has no output {field_name}")
            return f"v_{base}[{field_name!r}]", target.type
        if isinstance(element, tf.SubscriptList) and variable is not None \
                and variable.type == "ARRAY":
            (index,) = element.subscripts
            code, kind = self._expression(index, "DINT")
            if kind not in ("DINT", "ANY_INT"):
                raise StError(f"index {index} is not an integer")
            high = variable.lower + len(variable.initial) - 1
            return (f"v_{base}[_index({code}, {variable.lower}, {high})]",
                    variable.element_type)
        raise StError(f"the executor does not evaluate {node}")

    def _binary(self, node: object, expected: str | None) -> tuple[str, str]:
        op = str(node.op).upper()
        left, left_kind = self._expression(node.left, None if op in _COMPARE else expected)
        right, right_kind = self._expression(node.right, left_kind if left_kind in REAL_TYPES
                                             else None)
        if left_kind not in REAL_TYPES and right_kind in REAL_TYPES:
            left, left_kind = self._expression(node.left, right_kind)
        kind = _common(left_kind, right_kind, node)
        if op in ("+", "-", "*", "/") and kind in (*REAL_TYPES, "DINT", "ANY_INT"):
            if op == "/":
                return f"_divide({left}, {right})", kind
            return f"({left} {op} {right})", kind
        if op in _COMPARE:
            return f"({left} {_COMPARE[op]} {right})", "BOOL"
        if op in ("AND", "OR") and kind == "BOOL":
            return f"({left} {op.lower()} {right})", "BOOL"
        if op in ("AND", "OR") and kind in ("DWORD", "ANY_INT"):
            return f"({left} {'&' if op == 'AND' else '|'} {right})", "DWORD"
        raise StError(f"operator {op} on {left_kind} and {right_kind}: {node}")

    def _function(self, node: object, expected: str | None) -> tuple[str, str]:
        name = str(node.name.name).upper()
        arguments = []
        for parameter in node.parameters:
            if parameter.name is not None:
                raise StError(f"named argument in {node}")
            arguments.append(self._expression(parameter.value, expected))
        kinds = {k for _, k in arguments}
        if len(kinds) != 1 or not kinds <= set(REAL_TYPES):
            raise StError(f"{name} of {sorted(kinds)}: the printer calls functions on one "
                          f"real type only ({node})")
        (kind,) = kinds
        codes = [c for c, _ in arguments]
        if name in ("SQRT", "EXP", "LN") and len(codes) == 1:
            suffix = "32" if kind == "REAL" else "64"
            return f"_{name.lower()}{suffix}({codes[0]})", kind
        if name == "ABS" and len(codes) == 1:
            return f"abs({codes[0]})", kind
        if name in ("MIN", "MAX") and len(codes) >= 2:
            return f"{name.lower()}({', '.join(codes)})", kind
        if name == "LIMIT" and len(codes) == 3:
            return f"min(max({codes[1]}, {codes[0]}), {codes[2]})", kind
        raise StError(f"the executor does not know the function {name}/{len(codes)}")


_COMPARE = {"<": "<", ">": ">", "<=": "<=", ">=": ">=", "=": "==", "<>": "!="}


def _common(left: str, right: str, node: object) -> str:
    if left == right:
        return left
    if {left, right} <= {"ANY_INT", "DINT"}:
        return "DINT"
    if {left, right} <= {"ANY_INT", "DWORD"}:
        return "DWORD"
    if {left, right} <= {"ANY_INT", "WORD"}:
        return "WORD"
    raise StError(f"mixed types {left} and {right}: {node}")


def _check_assignable(target: str, value: str, node: object) -> None:
    if target == value or (value == "ANY_INT" and target in INTEGER_TYPES):
        return
    raise StError(f"assignment of {value} to {target}: {node}")


def _index(k: int, low: int, high: int) -> int:
    if not low <= k <= high:
        raise StError(f"index {k} outside [{low}..{high}]")
    return k - low


def _divide(a: object, b: object) -> object:
    if b == 0:
        raise StError("division by zero")
    return a / b


def _checked(name: str, ok: bool, value: float) -> None:
    if not ok:
        raise StError(f"{name} of {value!r}: outside its domain (a PLC may fault)")


def _sqrt64(a: float) -> float:
    _checked("SQRT", a >= 0, a)
    return math.sqrt(a)


def _ln64(a: float) -> float:
    _checked("LN", a > 0, a)
    return math.log(a)


def _exp64(a: float) -> float:
    _checked("EXP", a < 709.78, a)
    return math.exp(a)


def _sqrt32(a: np.float32) -> np.float32:
    return F32(_sqrt64(float(a)))


def _ln32(a: np.float32) -> np.float32:
    return F32(_ln64(float(a)))


def _exp32(a: np.float32) -> np.float32:
    _checked("EXP", a < 88.72, a)
    return F32(math.exp(float(a)))


_RUNTIME = {"_index": _index, "_divide": _divide, "_sqrt64": _sqrt64, "_ln64": _ln64,
            "_exp64": _exp64, "_sqrt32": _sqrt32, "_ln32": _ln32, "_exp32": _exp32}


# --- running an estimator block as the C harness runs the C -------------------------------
OUTPUTS = (*OUTPUT_NAMES, "status")
#: IEEE 754's quiet invalid operations (inf - inf is NaN, as the finiteness test takes on a
#: PLC), where numpy would warn on a float32 one; a decorator, once per run, not per step.
QUIET = np.errstate(invalid="ignore")


class EstimatorBlock:
    """A compiled estimator FUNCTION_BLOCK with the C harness's `run` and `one_step`."""

    def __init__(self, unit: Unit, real_type: str) -> None:
        self.unit = unit
        self.cast = REAL_TYPES[real_type]
        self.states = [n for n, v in unit.variables.items()
                       if v.section == "var" and v.type == real_type]

    def instance(self) -> dict:
        """A fresh instance with Enable TRUE, as a task that runs the estimator calls it."""
        return {**self.unit.instance(), "enable": True}

    def _feed(self, instance: dict, inputs: dict[str, np.ndarray], k: int) -> None:
        for name, values in inputs.items():
            instance[name] = self.cast(values[k])

    @QUIET
    def run(self, inputs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Every sample in order from a fresh instance (it initialises on the first call)."""
        count = len(next(iter(inputs.values())))
        instance = self.instance()
        out = {n: np.empty(count, dtype=np.uint32 if n == "status" else np.float64)
               for n in OUTPUTS}
        for k in range(count):
            self._feed(instance, inputs, k)
            self.unit.run(instance)
            for name in OUTPUTS:
                out[name][k] = instance[name]
        return out

    @QUIET
    def one_step(self, states: dict[str, np.ndarray], inputs: dict[str, np.ndarray]
                 ) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
        """For each k, one call from states[k] (initialised) with inputs[k]."""
        count = len(next(iter(inputs.values())))
        instance = self.instance()
        out = {n: np.empty(count, dtype=np.uint32 if n == "status" else np.float64)
               for n in OUTPUTS}
        after = {n: np.empty(count) for n in self.states}
        columns = [(n, states[n]) for n in self.states]
        for k in range(count):
            for name, values in columns:
                instance[name] = self.cast(values[k])
            instance["initialised"] = True
            self._feed(instance, inputs, k)
            self.unit.run(instance)
            for name in OUTPUTS:
                out[name][k] = instance[name]
            for name, _ in columns:
                after[name][k] = instance[name]
        return out, after


def load_block(path: str, real_type: str) -> EstimatorBlock:
    """The estimator block of one generated `.st` file."""
    with open(path, encoding="utf-8") as handle:
        (unit,) = Library().load(handle.read())
    return EstimatorBlock(unit, real_type)


@QUIET
def run_testbench(block_source: str, testbench_source: str) -> dict:
    """Call the test bench PROGRAM until it is done; its final variables."""
    library = Library()
    library.load(block_source)
    (bench,) = library.load(testbench_source)
    instance = bench.instance()
    for _ in range(len(instance["in_x"]) + 1):
        if instance["done"]:
            break
        bench.run(instance)
    return instance


# --- the REAL test bench's margins, measured ----------------------------------------------
#: The configurations the REAL bench's tolerances were measured on (docs/plc.md).
MARGIN_CASES = (("default", "", "sta"), ("default", "", "hosm"),
                ("HOSM N = 3", "[hosm]\norder = 3\n", "hosm"),
                ("HOSM N = 5", "[hosm]\norder = 5\n", "hosm"),
                ("fs = 1 kHz", "[sampling]\nfs = 1000.0\n", "sta"))


def bench_margins(config_text: str, estimator: str) -> list[tuple[str, int, int, str, float,
                                                                  float]]:
    """Per window and output of the REAL test bench: (window, first, last, output, the
    largest |executor REAL - float64 reference| in it, its tolerance)."""
    from codegen.config import config_from_dict, read_toml
    from codegen.model.estimators import BUILDERS
    from codegen.pipeline import render_all
    from codegen.targets.st.backend import testbench_vectors, windows
    from codegen.targets.st.printer import REAL
    from firmware_sim.world.scenarios import st_bench_scenario

    config = config_from_dict(read_toml(config_text, "margins"), "margins")
    model = BUILDERS[estimator](config)
    name = config.sta.name if estimator == "sta" else config.hosm.name
    bench = st_bench_scenario(config)
    files = {str(k): v
             for k, v in render_all(config, ["st-real"], estimator, st_bench=bench).items()}
    inputs, expected, _ = testbench_vectors(model, bench, REAL)
    out = EstimatorBlock(Library().load(files[f"st-real/{name}.st"])[0], "REAL").run(inputs)
    rows = []
    for window in windows(model, REAL, inputs, expected):
        for tol in window.tolerances:
            part = slice(window.first - 1, window.last)
            error = float(np.max(np.abs(out[tol.output][part] - expected[tol.output][part]),
                                 initial=0.0))
            rows.append((window.name[:-1].lower(), window.first, window.last, tol.output,
                         error, tol.absolute))
    return rows


if __name__ == "__main__":
    print("case | estimator | window | output | max |REAL - float64| | tolerance | ratio")
    for label, text, estimator in MARGIN_CASES:
        for window, first, last, output, error, tolerance in bench_margins(text, estimator):
            print(f"{label} | {estimator} | {window} {first}..{last} | {output} | "
                  f"{error:.3g} | {tolerance:.3g} | {error / tolerance:.2f}")
