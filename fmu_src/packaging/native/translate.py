"""Translate the model's Python functions into C, keeping Python's order of operations.

The physics and the control law of the native editions are not written in C by
hand: this module reads the source of :mod:`furuta_model` (``dynamics.py``,
``integrator.py``) and of :mod:`controllers` (``law.py``, ``rbf.py``) with :mod:`ast`
and writes C functions that compute exactly what the Python computes, operation for
operation: every binary operation is parenthesised as Python groups it, so that with
``-ffp-contract=off`` (no fused multiply-add) the C and the Python give the same bits.

What the translator accepts is the small language the model is written in:

* values: ``float`` (C ``double``), ``int`` (``long long``), ``bool``,
  tuples of floats (C arrays), the parameters object (``p.m2`` is
  ``p->m2``) and a function passed as an argument (``rk4_step(dynamics, ...)``:
  the callee is specialised for it, as is a ``*args`` forwarded to it);
* statements: assignment (also tuple unpacking), ``return``, ``if``/``else``,
  ``for _ in range(n)``, ``for a, b in zip(A, B)`` and ``for a in A`` over
  tuples of one known length, ``raise`` in a function that returns a count
  (translated to ``return -1``), docstrings;
* expressions: ``+ - * /``, ``x ** n`` of a float and an integer constant
  (libm's ``pow``), unary ``-`` and ``not``, ``and``/``or``, one
  comparison, ``a if c else b``, constant indexing of a tuple, ``A + B`` of
  two tuples, the module's numeric constants and tuples of floats, calls of
  the translated functions, of
  ``math.sin cos tan tanh exp log sqrt isfinite ceil floor``, of
  ``abs``, ``max``, ``min`` (two arguments of one type, Python's
  semantics: ``max(a, b)`` is ``b if b > a else a``), ``float("inf")``, and
  ``tuple(e for a, b in zip(A, B))`` (or of a list comprehension; one
  ``for``, no ``if``).  ``sum()`` is refused: Python 3.12 sums floats
  compensated, the C would not.

Anything else is a :class:`TranslationError` that names the file and line.
"""

from __future__ import annotations

import ast
import importlib
import inspect
from dataclasses import dataclass, field
from pathlib import Path

from .c_types import (
    BOOL,
    DOUBLE,
    INT,
    PARAMS,
    Function,
    TranslationError,
    Tuple,
    c_double,
    c_string,
)
from .expressions import Expressions

# -- the source ---------------------------------------------------------------------


@dataclass
class Source:
    """The functions and constants of the model's modules, by name."""

    functions: dict = field(default_factory=dict)  # name -> (ast.FunctionDef, path, module)
    modules: dict = field(default_factory=dict)  # path -> imported module

    @classmethod
    def of_modules(cls, *names: str) -> Source:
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
    params: list  # (C name, type)
    result: object  # type, or None before it is known
    module: str = ""  # the Python module it comes from
    body: list = field(default_factory=list)
    locals: dict = field(default_factory=dict)
    raises: list = field(default_factory=list)


def _condition(code: str) -> str:
    """``code`` in the parentheses of a C ``if``, without a second pair around it (clang warns
    of ``if ((a == b))``)."""
    if code.startswith("(") and code.endswith(")"):
        depth = 0
        for i, ch in enumerate(code):
            depth += {"(": 1, ")": -1}.get(ch, 0)
            if depth == 0 and i < len(code) - 1:
                break
        else:
            return code
    return f"({code})"


class Translator(Expressions):
    """Translates functions of a :class:`Source`, specialising them by argument types."""

    def __init__(self, source: Source, prefix: str, params_struct: str):
        self.source = source
        self.prefix = prefix
        self.params_struct = params_struct
        self.done: dict = {}  # (python name, arg types) -> CFunction
        self.order: list = []  # CFunctions, callees first
        self._temps = 0

    # -- errors ---------------------------------------------------------------

    def _where(self, node) -> str:
        return f"{self._path}:{getattr(node, 'lineno', '?')}"

    def fail(self, node, what: str):
        raise TranslationError(
            f"{self._where(node)}: {what} is not supported by the C "
            f"generator (fmu_src/packaging/native/translate.py)"
        )

    # -- functions ---------------------------------------------------------------

    def function(self, name: str, arg_types: tuple) -> CFunction:
        """The C function for ``name`` called with ``arg_types`` (translated once)."""
        key = (name, arg_types)
        if key in self.done:
            return self.done[key]
        if name not in self.source.functions:
            raise TranslationError(f"{name}() is not a function of the translated modules")
        node, path, module = self.source.functions[name]
        saved = (
            getattr(self, "_path", None),
            getattr(self, "_module", None),
            getattr(self, "_fn", None),
            getattr(self, "_env", None),
        )
        self._path, self._module = path, module
        params, env = self._bind(node, arg_types)
        suffix = "".join(f"__{t.name}" for t in arg_types if isinstance(t, Function))
        fn = CFunction(f"{self.prefix}{name}{suffix}", name, params, None, module=module.__name__)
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
        if len(arg_types) < len(names) - len(a.defaults) or (
            len(arg_types) > len(names) and a.vararg is None
        ):
            self.fail(node, f"a call of {node.name} with {len(arg_types)} arguments")
        params, env = [], {}
        for pname, ptype in zip(names, arg_types):
            self._declare_param(pname, ptype, params, env)
        if a.vararg is not None:
            extra = arg_types[len(names) :]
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
        if (
            isinstance(node, ast.Expr)
            and isinstance(node.value, ast.Constant)
            and isinstance(node.value.value, str)
        ):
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
            out.append(f"{pad}if {_condition(self._truth(cond, ctype, node))} {{")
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
        if node.orelse:
            self.fail(node, "a for loop with an else")
        if not (
            isinstance(it, ast.Call) and isinstance(it.func, ast.Name) and it.func.id == "range"
        ):
            _, _, body = self.iteration(node.target, it, out, pad)
            out.extend(body)
            for stmt in node.body:
                self.statement(stmt, out, depth + 1)
            out.append(f"{pad}}}")
            return
        if len(it.args) != 1 or it.keywords:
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
        lines = [f"/* {fn.python_name}() of {fn.module}, translated */", self.signature(fn) + "\n{"]
        for pname, ptype in fn.params:
            if isinstance(ptype, Tuple):
                base = pname[: -len("_in")]
                lines.append(f"    double {base}[{ptype.size}];")
        for name, ctype in fn.locals.items():
            lines.append(f"    {self.c_type(ctype, name, False)};")
        for pname, ptype in fn.params:
            if isinstance(ptype, Tuple):
                base = pname[: -len("_in")]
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


__all__ = [
    "BOOL",
    "DOUBLE",
    "Function",
    "INT",
    "PARAMS",
    "Source",
    "TranslationError",
    "Tuple",
    "c_double",
    "c_string",
    "translate",
]
