"""A CasADi SX function's numeric constants as an input: one compiled function for every
set of numbers of the same expression graph.

The plant of a bridge is built with its parameters folded in as constants (CasADi
simplifies as it builds: ``c1*(c2*x)`` becomes ``(c1*c2)*x``, ``1*x`` becomes ``x``),
so its arithmetic is fixed by those numbers. Lifting the folded function's constants
into an input ``k`` keeps that arithmetic operation for operation (each instruction is
rebuilt on the same operands, a constant read from ``k`` instead of the code) while the
numbers change at run time: the compiled function of one bridge, handed another
bridge's constants, computes what that bridge's own compiled function would, bit for
bit. Two bridges whose folding gave the same graph have the same :attr:`Lifted.key`.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

import casadi as ca
import numpy as np

__all__ = ["Lifted", "lift_constants"]


@dataclass(frozen=True)
class Lifted:
    functions: tuple[ca.Function, ...]  # each the original's inputs with "k" among them
    constants: np.ndarray  # k: every function's constants, in order
    key: str  # the graphs' instructions (operations and operands, no numbers)


def lift_constants(functions, position: int | None = None) -> Lifted:
    """``functions`` (SX functions without free variables) with their constants moved
    into one shared input ``k``, inserted before input ``position`` (None: after the last).

    Each use of a constant gets a slot of its own, in the order of the instructions that
    read them: CasADi shares a constant's node among its uses when the value is an
    integer or was met before, which the numbers alone decide, and the lifted graph does
    not depend on that (the plants of two bridges lift to the same functions; CasADi
    orders a function's instructions by its graph, a constant placed where it is first
    read)."""
    fns = list(functions)
    rebuilt = [_rebuild(f) for f in fns]
    syms = [s for _, _, ss, _ in rebuilt for s in ss]
    k = ca.vertcat(*syms) if syms else ca.SX(0, 1)
    out_fns, h = [], hashlib.sha256()
    for f, (ins, outs, _, _) in zip(fns, rebuilt):
        at = len(ins) if position is None else position
        names = [f.name_in(i) for i in range(f.n_in())]
        g = ca.Function(f.name(), [*ins[:at], k, *ins[at:]], outs, [*names[:at], "k", *names[at:]],
                        [f.name_out(i) for i in range(f.n_out())])
        out_fns.append(g)
        h.update(g.serialize().encode())
    return Lifted(tuple(out_fns), np.array([v for _, _, _, vs in rebuilt for v in vs], float), h.hexdigest()[:24])


def _inputs(f: ca.Function) -> list:
    return [ca.SX.sym(f.name_in(i), f.sparsity_in(i)) for i in range(f.n_in())]


def _rebuild(f: ca.Function):
    """``f``'s outputs rebuilt instruction by instruction on fresh symbols of its inputs,
    each use of a constant a fresh symbol: (inputs, outputs, those symbols, their values)."""
    if f.has_free():
        raise ValueError(f"{f.name()} has free variables: nothing to lift")
    ins = _inputs(f)
    outs = [ca.SX(f.sparsity_out(i)) for i in range(f.n_out())]
    w: list = [None] * f.sz_w()
    const: dict[int, float] = {}  # work slot -> the constant it holds
    syms, vals = [], []

    def operand(slot):
        if slot in const:
            s = ca.SX.sym("k")
            syms.append(s)
            vals.append(const[slot])
            return s
        return w[slot]

    for i in range(f.n_instructions()):
        op, a, o = f.instruction_id(i), f.instruction_input(i), f.instruction_output(i)
        if op == ca.OP_CONST:
            const[o[0]] = float(f.instruction_constant(i))
            continue
        if op == ca.OP_OUTPUT:
            outs[o[0]].nz[o[1]] = operand(a[0])
            continue
        if op == ca.OP_INPUT:
            value = ins[a[0]].nz[a[1]]
        elif len(a) == 2:
            value = ca.SX.binary(op, operand(a[0]), operand(a[1]))
        elif len(a) == 1:
            value = ca.SX.unary(op, operand(a[0]))
        else:
            raise ValueError(f"{f.name()}: instruction {i} (operation {op}) has {len(a)} operands")
        const.pop(o[0], None)
        w[o[0]] = value
    return ins, outs, syms, vals
