"""Straight-line C and Python from a scalar CasADi (SX) Function's instructions.

CasADi's own code generator writes a runtime (memory checkout, sparsity tables, unused
arguments) that does not compile under ``-Wextra -Werror`` and cannot switch to float
without precision warnings. The algorithm is what we need, so both back ends are emitted
from CasADi's instruction list: the same operations in the same order, which is why the
C controller and its Python twin agree to rounding.
"""

from __future__ import annotations

import math

import casadi as ca

__all__ = ["emit_c", "emit_python", "python_function"]


def _ops():
    return {getattr(ca, n): n[3:] for n in dir(ca) if n.startswith("OP_")}


_BINARY_C = {"ADD": "{0} + {1}", "SUB": "{0} - {1}", "MUL": "{0} * {1}", "DIV": "{0} / {1}",
             "LT": "(ro_real)({0} < {1})", "LE": "(ro_real)({0} <= {1})", "EQ": "(ro_real)({0} == {1})",
             "NE": "(ro_real)({0} != {1})", "AND": "(ro_real)({0} != 0 && {1} != 0)",
             "OR": "(ro_real)({0} != 0 || {1} != 0)", "FMIN": "RO_FMIN({0}, {1})", "FMAX": "RO_FMAX({0}, {1})",
             "POW": "RO_POW({0}, {1})", "CONSTPOW": "RO_POW({0}, {1})",
             "IF_ELSE_ZERO": "({0} != 0 ? {1} : RO_R(0.0))"}
_UNARY_C = {"NEG": "-{0}", "EXP": "RO_EXP({0})", "SQRT": "RO_SQRT({0})", "SQ": "{0} * {0}",
            "FABS": "RO_FABS({0})", "LOG": "RO_LOG({0})", "NOT": "(ro_real)({0} == 0)", "TWICE": "2 * {0}",
            "INV": "RO_R(1.0) / {0}", "ASSIGN": "{0}"}
_BINARY_PY = {"ADD": "{0} + {1}", "SUB": "{0} - {1}", "MUL": "{0} * {1}", "DIV": "{0} / {1}",
              "LT": "float({0} < {1})", "LE": "float({0} <= {1})", "EQ": "float({0} == {1})",
              "NE": "float({0} != {1})", "AND": "float({0} != 0 and {1} != 0)",
              "OR": "float({0} != 0 or {1} != 0)", "FMIN": "_fmin({0}, {1})", "FMAX": "_fmax({0}, {1})",
              "POW": "_pow({0}, {1})", "CONSTPOW": "_pow({0}, {1})",
              "IF_ELSE_ZERO": "({1} if {0} != 0 else 0.0)"}
_UNARY_PY = {"NEG": "-{0}", "EXP": "_exp({0})", "SQRT": "_sqrt({0})", "SQ": "{0} * {0}",
             "FABS": "abs({0})", "LOG": "_log({0})", "NOT": "float({0} == 0)", "TWICE": "2 * {0}",
             "INV": "1.0 / {0}", "ASSIGN": "{0}"}


def _check_scalar(f: ca.Function) -> None:
    if not f.is_a("SXFunction"):
        raise TypeError(f"{f.name()}: only SX functions can be emitted")
    for i in range(f.n_in()):
        if f.nnz_in(i) != 1:
            raise TypeError(f"{f.name()}: input {f.name_in(i)} is not scalar")
    for i in range(f.n_out()):
        if f.nnz_out(i) != 1:
            raise TypeError(f"{f.name()}: output {f.name_out(i)} is not dense scalar")


def _body(f: ca.Function, binary: dict, unary: dict, var, lit, inp, out) -> list[str]:
    names = _ops()
    lines = []
    for k in range(f.n_instructions()):
        op = names[f.instruction_id(k)]
        i, o = f.instruction_input(k), f.instruction_output(k)
        if op == "INPUT":
            lines.append(f"{var(o[0])} = {inp(i[0])}")
        elif op == "OUTPUT":
            lines.append(f"{out(o[0])} = {var(i[0])}")
        elif op == "CONST":
            lines.append(f"{var(o[0])} = {lit(f.instruction_constant(k))}")
        elif op in binary:
            lines.append(f"{var(o[0])} = " + binary[op].format(var(i[0]), var(i[1])))
        elif op in unary:
            lines.append(f"{var(o[0])} = " + unary[op].format(var(i[0])))
        else:
            raise NotImplementedError(f"{f.name()}: CasADi operation {op} has no emitter")
    return lines


def _c_literal(x: float) -> str:
    if math.isnan(x) or math.isinf(x):
        raise ValueError("non-finite constant in a generated function")
    return f"RO_R({x!r})"


def emit_c(f: ca.Function, name: str) -> str:
    """``static void name(<inputs by value>, ro_real out[n_out])`` in C99."""
    _check_scalar(f)
    args = ", ".join(f"ro_real {f.name_in(i)}" for i in range(f.n_in()))
    head = [f"/* generated from the CasADi graph {f.name()}: outputs " +
            ", ".join(f"[{i}] {f.name_out(i)}" for i in range(f.n_out())) + " */",
            f"static void {name}({args}, ro_real out[{f.n_out()}])", "{",
            f"    ro_real w[{max(1, f.sz_w())}];"]
    body = _body(f, _BINARY_C, _UNARY_C, lambda j: f"w[{j}]", _c_literal,
                 lambda j: f.name_in(j), lambda j: f"out[{j}]")
    return "\n".join(head + [f"    {ln};" for ln in body] + ["}", ""])


def emit_python(f: ca.Function, name: str) -> str:
    _check_scalar(f)
    args = ", ".join(f.name_in(i) for i in range(f.n_in()))
    head = [f"def {name}({args}):", f"    w = [0.0] * {max(1, f.sz_w())}", f"    out = [0.0] * {f.n_out()}"]
    body = _body(f, _BINARY_PY, _UNARY_PY, lambda j: f"w[{j}]", lambda x: repr(float(x)),
                 lambda j: f.name_in(j), lambda j: f"out[{j}]")
    return "\n".join(head + [f"    {ln}" for ln in body] + ["    return out", ""])


def _nan_sqrt(x):
    return math.sqrt(x) if x >= 0 else math.nan


def _safe_div_pow(x, y):
    try:
        return math.pow(x, y)
    except (ValueError, OverflowError):
        return math.nan


def python_function(f: ca.Function, name: str = "fn"):
    """Compile the emitted Python source; C-like semantics (NaN, not exceptions)."""
    ns = {"_exp": lambda x: math.exp(x) if x < 709.78 else math.inf, "_sqrt": _nan_sqrt,
          "_log": lambda x: math.log(x) if x > 0 else (-math.inf if x == 0 else math.nan),
          "_pow": _safe_div_pow,
          "_fmin": lambda a, b: b if a != a else (a if b != b else min(a, b)),
          "_fmax": lambda a, b: b if a != a else (a if b != b else max(a, b))}
    exec(compile(emit_python(f, name), f"<generated {name}>", "exec"), ns)
    return ns[name]
