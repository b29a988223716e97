"""Expressions of the model's Python in C: the half of :class:`~.translate.Translator` that
reads ``ast`` expressions (see :mod:`.translate` for what is accepted)."""

from __future__ import annotations

import ast
import math

from .c_types import BOOL, DOUBLE, INT, MATH, PARAMS, Function, Tuple, c_double

_BINARY = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/"}
_COMPARE = {ast.Lt: "<", ast.LtE: "<=", ast.Gt: ">", ast.GtE: ">=", ast.Eq: "==", ast.NotEq: "!="}


class Expressions:
    """Mixin of :class:`~.translate.Translator`: ``expr(node, out, pad) -> (C code, type)``.

    Relies on the translator's ``fail``, ``function``, ``_truth``, ``source``,
    ``_env``, ``_module`` and ``_fn``.
    """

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
            constant = self._tuple_constant(node)
            if constant is not None:
                return self._tuple_of(constant, node, out, pad)
            return self.name(node)
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Pow):
            return self.power(node, out, pad)
        if isinstance(node, ast.BinOp):
            op = _BINARY.get(type(node.op))
            if op is None:
                self.fail(node, f"the operator {type(node.op).__name__}")
            left, lt = self.expr(node.left, out, pad)
            right, rt = self.expr(node.right, out, pad)
            if op == "+" and isinstance(lt, Tuple) and isinstance(rt, Tuple):
                return self._concatenate(left, lt, right, rt, out, pad)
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
            if not isinstance(bt, Tuple) or not (
                isinstance(index, ast.Constant) and isinstance(index.value, int)
            ):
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
            return self._tuple_of(items, node, out, pad)
        if isinstance(node, ast.Call):
            return self.call(node, out, pad)
        self.fail(node, f"the expression {type(node).__name__}")

    def _tuple_of(self, items, node, out, pad):
        """A new C array of the C expressions (or floats) ``items``."""
        temp = self._temp(Tuple(len(items)), out, pad)
        for i, code in enumerate(items):
            out.append(f"{pad}{temp}[{i}] = {code if isinstance(code, str) else c_double(code)};")
        return temp, Tuple(len(items))

    def _tuple_constant(self, node: ast.Name):
        """The module's tuple of floats named ``node`` (None if it is no such constant)."""
        if node.id in self._env or node.id in self.source.functions:
            return None
        value = getattr(self._module, node.id, None)
        if not isinstance(value, tuple):
            return None
        if not value or not all(isinstance(v, float) for v in value):
            self.fail(node, f"the constant {node.id} (a tuple other than of floats)")
        return value

    def _concatenate(self, left, lt, right, rt, out, pad):
        """``a + b`` of two tuples: a new array of both."""
        temp = self._temp(Tuple(lt.size + rt.size), out, pad)
        out.append(f"{pad}memcpy({temp}, {left}, {lt.size} * sizeof(double));")
        out.append(f"{pad}memcpy({temp} + {lt.size}, {right}, {rt.size} * sizeof(double));")
        return temp, Tuple(lt.size + rt.size)

    def power(self, node: ast.BinOp, out, pad):
        """``x ** n`` of a float and an integer constant: libm's pow, as CPython's float ``**``
        (``py_pow``: a call the C compiler cannot turn into ``x * x``, which differs from
        pow in the last bit now and then)."""
        exponent = node.right
        if not (
            isinstance(exponent, ast.Constant)
            and isinstance(exponent.value, int)
            and not isinstance(exponent.value, bool)
        ):
            self.fail(node, "the operator Pow other than to an integer constant")
        base, bt = self.expr(node.left, out, pad)
        if bt != DOUBLE:
            self.fail(node, f"the operator Pow of a {bt} (only a float to an integer constant)")
        return f"py_pow({base}, {float(exponent.value)!r})", DOUBLE

    # -- iteration over tuples of a known length: comprehensions and for loops ----

    def iteration(self, target, iterable, out, pad):
        """Open a C loop over ``iterable`` (a tuple, or ``zip`` of tuples of one length) that
        binds ``target``; returns (the loop's length, the lines the loop body starts with)."""
        if (
            isinstance(iterable, ast.Call)
            and isinstance(iterable.func, ast.Name)
            and iterable.func.id == "zip"
            and "zip" not in self._env
        ):
            if iterable.keywords or not iterable.args:
                self.fail(iterable, "zip() with keywords or without arguments")
            operands = [self.expr(a, out, pad) for a in iterable.args]
            if not isinstance(target, ast.Tuple) or len(target.elts) != len(operands):
                self.fail(target, f"unpacking other than {len(operands)} names from zip()")
            names = target.elts
        else:
            operands = [self.expr(iterable, out, pad)]
            names = [target]
        sizes = {t.size if isinstance(t, Tuple) else None for _, t in operands}
        if None in sizes:
            self.fail(iterable, "iterating over other than tuples of a known length")
        if len(sizes) != 1:
            self.fail(iterable, f"zip() of tuples of different lengths {sorted(sizes)}")
        size = sizes.pop()
        index = self._temp(INT, out, pad)
        body = []
        for name, (code, _) in zip(names, operands):
            if not isinstance(name, ast.Name):
                self.fail(name, "a loop target other than names")
            var = self._local(name.id, DOUBLE, name)
            body.append(f"{pad}    {var} = {code}[{index}];")
        out.append(f"{pad}for ({index} = 0; {index} < {size}; ++{index}) {{")
        return size, index, body

    def comprehension(self, node, out, pad):
        """``tuple(e for a, b in zip(A, B))`` (or of a list comprehension): a new array."""
        if len(node.generators) != 1 or node.generators[0].ifs or node.generators[0].is_async:
            self.fail(node, "a comprehension other than one `for` without `if`")
        gen = node.generators[0]
        header = []
        size, index, body = self.iteration(gen.target, gen.iter, header, pad)
        temp = self._temp(Tuple(size), out, pad)
        out.extend(header)
        out.extend(body)
        code, et = self.expr(node.elt, out, pad + "    ")
        if et == INT:
            code, et = f"(double){code}", DOUBLE
        if et != DOUBLE:
            self.fail(node.elt, f"a tuple holding a {et}")
        out.append(f"{pad}    {temp}[{index}] = {code};")
        out.append(f"{pad}}}")
        return temp, Tuple(size)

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
            self.fail(
                node,
                f"the name {node.id} (not a local, a translated function or a "
                f"numeric constant of the module)",
            )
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
        if (
            isinstance(func, ast.Attribute)
            and isinstance(func.value, ast.Name)
            and getattr(self._module, func.value.id, None) is math
        ):
            return func.attr
        if (
            isinstance(func, ast.Name)
            and func.id not in self._env
            and func.id not in self.source.functions
        ):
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
        if (
            isinstance(func, ast.Name)
            and func.id in ("max", "min", "abs", "float")
            and func.id not in self._env
        ):
            return self.builtin(func.id, node, out, pad)
        if isinstance(func, ast.Name) and func.id == "tuple" and "tuple" not in self._env:
            if len(node.args) != 1 or not isinstance(
                node.args[0], (ast.ListComp, ast.GeneratorExp)
            ):
                self.fail(node, "tuple() of other than one comprehension")
            return self.comprehension(node.args[0], out, pad)
        if isinstance(func, ast.Name) and func.id == "sum" and "sum" not in self._env:
            self.fail(
                node,
                "sum() (Python 3.12 sums floats compensated; write the loop `total = total + ...`)",
            )
        args = []
        for arg in node.args:
            if isinstance(arg, ast.Starred):
                if not isinstance(arg.value, ast.Name) or f"*{arg.value.id}" not in self._env:
                    self.fail(arg, "a starred argument other than the function's *args")
                args.extend(self._env[f"*{arg.value.id}"])
            else:
                args.append(self.expr(arg, out, pad))
        _, ftype = (
            self.expr(func, out, pad)
            if isinstance(func, ast.Name)
            else self.fail(func, "calling something other than a name")
        )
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
        for default in defaults[len(defaults) - missing :]:
            if not isinstance(default, ast.Name):
                self.fail(default, "a default that is not a module constant")
            value = getattr(module, default.id, None)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                self.fail(default, f"the default {default.id}")
            completed.append(
                (c_double(value), DOUBLE) if isinstance(value, float) else (f"{value}LL", INT)
            )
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


__all__ = ["Expressions"]
