"""Translate the model's Python functions into C, keeping Python's order of operations.

The physics of the native edition is not written in C by hand: this module
reads the source of :mod:`furuta_model` (``dynamics.py``, ``integrator.py``)
with :mod:`ast` and writes C functions that compute exactly what the Python
computes, operation for operation: every binary operation is parenthesised
as Python groups it, so that with ``-ffp-contract=off`` (no fused
multiply-add) the C and the Python give the same bits.

What the translator accepts is the small language the model is written in:

* values: ``float`` (C ``double``), ``int`` (``long long``), ``bool``,
  tuples of floats (C arrays), the parameters object (``p.m2`` is
  ``p->m2``) and a function passed as an argument (``rk4_step(dynamics, ...)``:
  the callee is specialised for it, as is a ``*args`` forwarded to it);
* statements: assignment (also tuple unpacking), ``return``, ``if``/``else``,
  ``for _ in range(n)``, ``raise`` in a function that returns a count
  (translated to ``return -1``), docstrings;
* expressions: ``+ - * /``, unary ``-`` and ``not``, ``and``/``or``, one
  comparison, ``a if c else b``, constant indexing of a tuple, the module's
  numeric constants, calls of the translated functions, of
  ``math.sin cos tan tanh exp log sqrt isfinite ceil floor`` and of
  ``abs``, ``max``, ``min`` (two arguments of one type, Python's
  semantics: ``max(a, b)`` is ``b if b > a else a``), ``float("inf")``.

Anything else is a :class:`TranslationError` that names the file and line.
"""

from __future__ import annotations

import ast
import importlib
import inspect
import math
from dataclasses import dataclass, field
from pathlib import Path


class TranslationError(ValueError):
    """The model's Python uses a construct the C generator does not translate."""


# -- types ------------------------------------------------------------------------

@dataclass(frozen=True)
class Tuple:
    """A tuple of ``size`` floats: a C array."""

    size: int


@dataclass(frozen=True)
class Function:
    """A module-level function passed as a value (specialised at the call)."""

    name: str


DOUBLE, INT, BOOL, PARAMS = "double", "long long", "bool", "params"
#: Calls of ``math`` and their C names; the value is (C function, result type).
MATH = {"sin": ("sin", DOUBLE), "cos": ("cos", DOUBLE), "tan": ("tan", DOUBLE),
        "tanh": ("tanh", DOUBLE), "exp": ("exp", DOUBLE), "log": ("log", DOUBLE),
        "sqrt": ("sqrt", DOUBLE), "isfinite": ("isfinite", BOOL),
        "ceil": ("(long long)ceil", INT), "floor": ("(long long)floor", INT)}
_BINARY = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/"}
_COMPARE = {ast.Lt: "<", ast.LtE: "<=", ast.Gt: ">", ast.GtE: ">=", ast.Eq: "==",
            ast.NotEq: "!="}


def c_double(value: float) -> str:
    """``value`` as a C literal that reads back to the same double."""
    if math.isnan(value):
        return "NAN"
    if math.isinf(value):
        return "INFINITY" if value > 0 else "(-INFINITY)"
    text = repr(float(value))
    return f"({text})" if text.startswith("-") else text


def c_string(text: str) -> str:
    """``text`` as a C string literal."""
    escaped = text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n")
    if not escaped.isascii():
        raise TranslationError(f"string {text!r} is not ASCII")
    return f'"{escaped}"'


# -- the source ---------------------------------------------------------------------

@dataclass
class Source:
    """The functions and constants of the model's modules, by name."""

    functions: dict = field(default_factory=dict)   # name -> (ast.FunctionDef, path, module)
    modules: dict = field(default_factory=dict)     # path -> imported module

    @classmethod
    def of_modules(cls, *names: str) -> "Source":
        source = cls()
        for name in names:
            module = importlib.import_module(name)
            path = Path(inspect.getfile(module))
            tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
            source.modules[path] = module
            for node in tree.body:
                if isinstance(node, ast.FunctionDef):
                    source.functions[node.name] = (node, path, module)
        return source


@dataclass
class CFunction:
    """One translated (specialised) function."""

    name: str
    python_name: str
    params: list            # (C name, type)
    result: object          # type, or None before it is known
    body: list = field(default_factory=list)
    locals: dict = field(default_factory=dict)
    raises: list = field(default_factory=list)


class Translator:
    """Translates functions of a :class:`Source`, specialising them by argument types."""

    def __init__(self, source: Source, prefix: str, params_struct: str):
        self.source = source
        self.prefix = prefix
        self.params_struct = params_struct
        self.done: dict = {}     # (python name, arg types) -> CFunction
        self.order: list = []    # CFunctions, callees first
        self._temps = 0

    # -- errors ---------------------------------------------------------------

    def _where(self, node) -> str:
        return f"{self._path}:{getattr(node, 'lineno', '?')}"

    def fail(self, node, what: str):
        raise TranslationError(f"{self._where(node)}: {what} is not supported by the C "
                               f"generator (fmu_src/packaging/native/translate.py)")

    # -- functions ---------------------------------------------------------------

    def function(self, name: str, arg_types: tuple) -> CFunction:
        """The C function for ``name`` called with ``arg_types`` (translated once)."""
        key = (name, arg_types)
        if key in self.done:
            return self.done[key]
        if name not in self.source.functions:
            raise TranslationError(f"{name}() is not a function of the translated modules")
        node, path, module = self.source.functions[name]
        saved = getattr(self, "_path", None), getattr(self, "_module", None), \
            getattr(self, "_fn", None), getattr(self, "_env", None)
        self._path, self._module = path, module
        params, env = self._bind(node, arg_types)
        suffix = "".join(f"__{t.name}" for t in arg_types if isinstance(t, Function))
        fn = CFunction(f"{self.prefix}{name}{suffix}", name, params, None)
        self.done[key] = fn
        self._fn, self._env = fn, env
        for stmt in node.body:
            self.statement(stmt, fn.body, 1)
        if fn.result is None:
            self.fail(node, f"function {name} without a return value")
        if fn.raises and fn.result != INT:
            self.fail(fn.raises[0], "raise in a function that does not return a count")
        self.order.append(fn)
        self._path, self._module, self._fn, self._env = saved
        return fn

    def _bind(self, node: ast.FunctionDef, arg_types: tuple):
        """C parameters and the environment (Python name -> (C expression, type))."""
        a = node.args
        if a.posonlyargs or a.kwonlyargs or a.kwarg:
            self.fail(node, "keyword-only or ** arguments")
        names = [arg.arg for arg in a.args]
        if len(arg_types) < len(names) - len(a.defaults) or \
                (len(arg_types) > len(names) and a.vararg is None):
            self.fail(node, f"a call of {node.name} with {len(arg_types)} arguments")
        params, env = [], {}
        for pname, ptype in zip(names, arg_types):
            self._declare_param(pname, ptype, params, env)
        if a.vararg is not None:
            extra = arg_types[len(names):]
            cnames = []
            for i, ptype in enumerate(extra):
                cname = f"{a.vararg.arg}_{i}"
                self._declare_param(cname, ptype, params, env)
                cnames.append(cname)
            env[f"*{a.vararg.arg}"] = [(env[n][0], env[n][1]) for n in cnames]
        return params, env

    def _declare_param(self, name, ptype, params, env):
        if isinstance(ptype, Function):
            env[name] = (None, ptype)
        elif isinstance(ptype, Tuple):
            params.append((f"{name}_in", ptype))
            env[name] = (name, ptype)
        else:
            params.append((name, ptype))
            env[name] = (name, ptype)

    # -- statements --------------------------------------------------------------

    def statement(self, node, out: list, depth: int) -> None:
        pad = "    " * depth
        if isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant) \
                and isinstance(node.value.value, str):
            return  # a docstring
        out.append(f"{pad}/* {self._path.name}:{node.lineno} */")
        if isinstance(node, ast.Assign):
            if len(node.targets) != 1:
                self.fail(node, "chained assignment")
            self.assign(node.targets[0], node.value, out, pad)
        elif isinstance(node, ast.Return):
            self.ret(node, out, pad)
        elif isinstance(node, ast.If):
            cond, ctype = self.expr(node.test, out, pad)
            out.append(f"{pad}if ({self._truth(cond, ctype, node)}) {{")
            for stmt in node.body:
                self.statement(stmt, out, depth + 1)
            if node.orelse:
                out.append(f"{pad}}} else {{")
                for stmt in node.orelse:
                    self.statement(stmt, out, depth + 1)
            out.append(f"{pad}}}")
        elif isinstance(node, ast.For):
            self.loop(node, out, depth)
        elif isinstance(node, ast.Raise):
            self._fn.raises.append(node)
            out.append(f"{pad}return -1;  /* raises in Python: the caller checks first */")
        else:
            self.fail(node, f"the statement {type(node).__name__}")

    def _truth(self, code, ctype, node) -> str:
        if ctype not in (BOOL, DOUBLE, INT):
            self.fail(node, f"the truth value of a {ctype}")
        return code if ctype == BOOL else f"({code} != 0)"

    def loop(self, node: ast.For, out, depth):
        pad = "    " * depth
        it = node.iter
        if node.orelse or not (isinstance(it, ast.Call) and isinstance(it.func, ast.Name)
                               and it.func.id == "range" and len(it.args) == 1
                               and not it.keywords):
            self.fail(node, "a for loop other than `for name in range(n)`")
        if not isinstance(node.target, ast.Name):
            self.fail(node, "a loop variable that is not a name")
        count, ctype = self.expr(it.args[0], out, pad)
        if ctype != INT:
            self.fail(node, "range() of a non-integer")
        var = self._local(node.target.id, INT, node)
        out.append(f"{pad}for ({var} = 0; {var} < {count}; ++{var}) {{")
        for stmt in node.body:
            self.statement(stmt, out, depth + 1)
        out.append(f"{pad}}}")

    def _local(self, name: str, ctype, node) -> str:
        """The C name of the local ``name`` of type ``ctype`` (declared at the top)."""
        known = self._env.get(name)
        if known is not None:
            if known[1] != ctype:
                self.fail(node, f"{name} holding a {ctype} after a {known[1]}")
            return known[0]
        cname = "i_" if name == "_" else name
        self._fn.locals[cname] = ctype
        self._env[name] = (cname, ctype)
        return cname

    def assign(self, target, value, out, pad):
        code, vtype = self.expr(value, out, pad)
        if isinstance(target, ast.Name):
            cname = self._local(target.id, vtype, target)
            if isinstance(vtype, Tuple):
                out.append(f"{pad}memcpy({cname}, {code}, sizeof {cname});")
            elif vtype in (DOUBLE, INT, BOOL):
                out.append(f"{pad}{cname} = {code};")
            else:
                self.fail(target, f"assigning a {vtype}")
        elif isinstance(target, ast.Tuple):
            if not isinstance(vtype, Tuple) or vtype.size != len(target.elts):
                self.fail(target, f"unpacking {len(target.elts)} names from a {vtype}")
            for i, elt in enumerate(target.elts):
                if not isinstance(elt, ast.Name):
                    self.fail(elt, "unpacking into something other than names")
                if elt.id == "_":
                    continue
                cname = self._local(elt.id, DOUBLE, elt)
                out.append(f"{pad}{cname} = {code}[{i}];")
        else:
            self.fail(target, f"assignment to a {type(target).__name__}")

    def ret(self, node, out, pad):
        if node.value is None:
            self.fail(node, "a bare return")
        code, vtype = self.expr(node.value, out, pad)
        fn = self._fn
        if fn.result is not None and fn.result != vtype:
            self.fail(node, f"returning a {vtype} after a {fn.result}")
        fn.result = vtype
        if isinstance(vtype, Tuple):
            out.append(f"{pad}memcpy(result_, {code}, {vtype.size} * sizeof(double));")
            out.append(f"{pad}return;")
        elif vtype in (DOUBLE, INT, BOOL):
            out.append(f"{pad}return {code};")
        else:
            self.fail(node, f"returning a {vtype}")

    # -- expressions ---------------------------------------------------------------

    def _temp(self, ctype, out, pad, code=None) -> str:
        self._temps += 1
        name = f"t{self._temps}_"
        self._fn.locals[name] = ctype
        if code is not None:
            out.append(f"{pad}{name} = {code};")
        return name

    def expr(self, node, out, pad):
        """(C expression, type) of ``node``; statements it needs go to ``out``."""
        if isinstance(node, ast.Constant):
            value = node.value
            if isinstance(value, bool):
                return ("1" if value else "0"), BOOL
            if isinstance(value, int):
                return f"{value}LL", INT
            if isinstance(value, float):
                return c_double(value), DOUBLE
            self.fail(node, f"the constant {value!r}")
        if isinstance(node, ast.Name):
            return self.name(node)
        if isinstance(node, ast.BinOp):
            op = _BINARY.get(type(node.op))
            if op is None:
                self.fail(node, f"the operator {type(node.op).__name__}")
            left, lt = self.expr(node.left, out, pad)
            right, rt = self.expr(node.right, out, pad)
            for t in (lt, rt):
                if t not in (DOUBLE, INT):
                    self.fail(node, f"arithmetic on a {t}")
            if op == "/" and lt == INT and rt == INT:
                left, lt = f"(double){left}", DOUBLE  # Python's / is true division
            return f"({left} {op} {right})", (INT if lt == rt == INT else DOUBLE)
        if isinstance(node, ast.UnaryOp):
            operand, ot = self.expr(node.operand, out, pad)
            if isinstance(node.op, ast.USub) and ot in (DOUBLE, INT):
                return f"(-{operand})", ot
            if isinstance(node.op, ast.Not):
                return f"(!{self._truth(operand, ot, node)})", BOOL
            self.fail(node, f"the unary operator {type(node.op).__name__}")
        if isinstance(node, ast.BoolOp):
            op = "&&" if isinstance(node.op, ast.And) else "||"
            parts = []
            for value in node.values:
                code, vt = self.expr(value, out, pad)
                if vt != BOOL:
                    self.fail(value, f"`{op}` of a {vt} (Python would return the operand)")
                parts.append(code)
            return "(" + f" {op} ".join(parts) + ")", BOOL
        if isinstance(node, ast.Compare):
            if len(node.ops) != 1:
                self.fail(node, "a chained comparison")
            op = _COMPARE.get(type(node.ops[0]))
            if op is None:
                self.fail(node, f"the comparison {type(node.ops[0]).__name__}")
            left, lt = self.expr(node.left, out, pad)
            right, rt = self.expr(node.comparators[0], out, pad)
            if lt not in (DOUBLE, INT) or rt not in (DOUBLE, INT):
                self.fail(node, "comparing non-numbers")
            return f"({left} {op} {right})", BOOL
        if isinstance(node, ast.IfExp):
            cond, ct = self.expr(node.test, out, pad)
            body, bt = self.expr(node.body, out, pad)
            other, ot = self.expr(node.orelse, out, pad)
            if bt != ot or bt not in (DOUBLE, INT, BOOL):
                self.fail(node, f"a conditional of a {bt} and a {ot}")
            return f"({self._truth(cond, ct, node)} ? {body} : {other})", bt
        if isinstance(node, ast.Attribute):
            return self.attribute(node)
        if isinstance(node, ast.Subscript):
            base, bt = self.expr(node.value, out, pad)
            index = node.slice
            if not isinstance(bt, Tuple) or not (isinstance(index, ast.Constant)
                                                 and isinstance(index.value, int)):
                self.fail(node, "indexing other than a tuple by a constant")
            i = index.value + (bt.size if index.value < 0 else 0)
            if not 0 <= i < bt.size:
                self.fail(node, f"index {index.value} of a tuple of {bt.size}")
            return f"{base}[{i}]", DOUBLE
        if isinstance(node, ast.Tuple):
            items = []
            for elt in node.elts:
                code, et = self.expr(elt, out, pad)
                if et == INT:
                    code, et = f"(double){code}", DOUBLE
                if et != DOUBLE:
                    self.fail(elt, f"a tuple holding a {et}")
                items.append(code)
            temp = self._temp(Tuple(len(items)), out, pad)
            for i, code in enumerate(items):
                out.append(f"{pad}{temp}[{i}] = {code};")
            return temp, Tuple(len(items))
        if isinstance(node, ast.Call):
            return self.call(node, out, pad)
        self.fail(node, f"the expression {type(node).__name__}")

    def name(self, node: ast.Name):
        if node.id in self._env:
            code, vtype = self._env[node.id]
            if isinstance(vtype, Function):
                return None, vtype
            return code, vtype
        if node.id in self.source.functions:
            return None, Function(node.id)
        value = getattr(self._module, node.id, None)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(node, f"the name {node.id} (not a local, a translated function or a "
                            f"numeric constant of the module)")
        if isinstance(value, int):
            return f"{value}LL", INT
        return c_double(value), DOUBLE

    def attribute(self, node: ast.Attribute):
        if isinstance(node.value, ast.Name) and node.value.id in self._env:
            code, vtype = self._env[node.value.id]
            if vtype == PARAMS:
                return f"{code}->{node.attr}", DOUBLE
        self.fail(node, "an attribute other than a field of the parameters")

    def _math_name(self, func) -> str | None:
        """The math function ``func`` names (``math.sin`` or an imported ``sin``), or None."""
        if isinstance(func, ast.Attribute) and isinstance(func.value, ast.Name) \
                and getattr(self._module, func.value.id, None) is math:
            return func.attr
        if isinstance(func, ast.Name) and func.id not in self._env \
                and func.id not in self.source.functions:
            value = getattr(self._module, func.id, None)
            if value is not None and getattr(math, func.id, None) is value:
                return func.id
        return None

    def call(self, node: ast.Call, out, pad):
        if node.keywords:
            self.fail(node, "keyword arguments")
        func = node.func
        mname = self._math_name(func)
        if mname is not None:
            if mname not in MATH or len(node.args) != 1:
                self.fail(node, f"math.{mname} with {len(node.args)} arguments")
            arg, at = self.expr(node.args[0], out, pad)
            if at not in (DOUBLE, INT):
                self.fail(node, f"math.{mname} of a {at}")
            cname, result = MATH[mname]
            return f"{cname}({arg})", result
        if isinstance(func, ast.Name) and func.id in ("max", "min", "abs", "float") \
                and func.id not in self._env:
            return self.builtin(func.id, node, out, pad)
        args = []
        for arg in node.args:
            if isinstance(arg, ast.Starred):
                if not isinstance(arg.value, ast.Name) or f"*{arg.value.id}" not in self._env:
                    self.fail(arg, "a starred argument other than the function's *args")
                args.extend(self._env[f"*{arg.value.id}"])
            else:
                args.append(self.expr(arg, out, pad))
        _, ftype = (self.expr(func, out, pad) if isinstance(func, ast.Name)
                    else self.fail(func, "calling something other than a name"))
        if not isinstance(ftype, Function):
            self.fail(node, f"calling a {ftype}")
        callee_node = self.source.functions.get(ftype.name, (None,))[0]
        if callee_node is None:
            self.fail(node, f"calling {ftype.name}")
        args = self._with_defaults(callee_node, args, node, out, pad)
        types = tuple(t for _, t in args)
        callee = self.function(ftype.name, types)
        cargs = [code for code, t in args if not isinstance(t, Function)]
        if isinstance(callee.result, Tuple):
            temp = self._temp(callee.result, out, pad)
            out.append(f"{pad}{callee.name}({', '.join(cargs + [temp])});")
            return temp, callee.result
        return f"{callee.name}({', '.join(cargs)})", callee.result

    def _with_defaults(self, fnode: ast.FunctionDef, args, node, out, pad):
        """``args`` completed by the callee's defaults (evaluated in its module)."""
        names = [a.arg for a in fnode.args.args]
        missing = len(names) - len(args)
        if missing <= 0:
            return args
        defaults = fnode.args.defaults
        if missing > len(defaults):
            self.fail(node, f"a call of {fnode.name} with too few arguments")
        module = self.source.functions[fnode.name][2]
        completed = list(args)
        for default in defaults[len(defaults) - missing:]:
            if not isinstance(default, ast.Name):
                self.fail(default, "a default that is not a module constant")
            value = getattr(module, default.id, None)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                self.fail(default, f"the default {default.id}")
            completed.append((c_double(value), DOUBLE) if isinstance(value, float)
                             else (f"{value}LL", INT))
        return completed

    def builtin(self, name: str, node: ast.Call, out, pad):
        if name == "float":
            arg = node.args[0] if len(node.args) == 1 else None
            if isinstance(arg, ast.Constant) and arg.value in ("inf", "-inf", "nan"):
                return c_double(float(arg.value)), DOUBLE
            self.fail(node, "float() of anything but 'inf', '-inf' or 'nan'")
        args = [self.expr(a, out, pad) for a in node.args]
        if name == "abs":
            if len(args) != 1 or args[0][1] not in (DOUBLE, INT):
                self.fail(node, "abs() of other than one number")
            code, t = args[0]
            return (f"fabs({code})" if t == DOUBLE else f"llabs({code})"), t
        if len(args) != 2 or args[0][1] != args[1][1] or args[0][1] not in (DOUBLE, INT):
            self.fail(node, f"{name}() of other than two numbers of one type")
        t = args[0][1]
        suffix = "d" if t == DOUBLE else "ll"
        return f"py_{name}_{suffix}({args[0][0]}, {args[1][0]})", t

    # -- output ------------------------------------------------------------------------

    def c_type(self, ctype, name: str, param: bool) -> str:
        if isinstance(ctype, Tuple):
            return f"const double {name}[{ctype.size}]" if param else f"double {name}[{ctype.size}]"
        if ctype == PARAMS:
            return f"const struct {self.params_struct} *{name}"
        if ctype == BOOL:
            return f"int {name}"
        return f"{ctype} {name}"

    def signature(self, fn: CFunction) -> str:
        params = [self.c_type(t, n, True) for n, t in fn.params]
        if isinstance(fn.result, Tuple):
            params.append(f"double result_[{fn.result.size}]")
            result = "void"
        else:
            result = "int" if fn.result == BOOL else fn.result
        return f"static {result} {fn.name}({', '.join(params) or 'void'})"

    def definition(self, fn: CFunction) -> str:
        lines = [f"/* {fn.python_name}() of furuta_model, translated */",
                 self.signature(fn) + "\n{"]
        for pname, ptype in fn.params:
            if isinstance(ptype, Tuple):
                base = pname[:-len("_in")]
                lines.append(f"    double {base}[{ptype.size}];")
        for name, ctype in fn.locals.items():
            lines.append(f"    {self.c_type(ctype, name, False)};")
        for pname, ptype in fn.params:
            if isinstance(ptype, Tuple):
                base = pname[:-len("_in")]
                lines.append(f"    memcpy({base}, {pname}, sizeof {base});")
        lines += fn.body
        lines.append("}")
        return "\n".join(lines)


def translate(source: Source, entries, prefix: str, params_struct: str):
    """Translate the functions ``entries`` ((name, arg types) pairs) and their callees.

    Returns
    -------
    (list of CFunction, str)
        The entry functions, in the order given, and the C definitions of every
        translated function (callees before callers).
    """
    tr = Translator(source, prefix, params_struct)
    fns = [tr.function(name, tuple(types)) for name, types in entries]
    return fns, "\n\n".join(tr.definition(f) for f in tr.order)


__all__ = ["BOOL", "DOUBLE", "Function", "INT", "PARAMS", "Source", "TranslationError",
           "Tuple", "c_double", "c_string", "translate"]
