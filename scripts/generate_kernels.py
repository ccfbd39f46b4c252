"""Generate ropekit/fem/_kernels.py: energy, strain and moment-load jets in closed form.

The strains of the paper (Eq. 3, 5-6, in the pole form of DESIGN.md) are written once here in
sympy; they and the energy density (Eq. 13) are differentiated once and twice symbolically with
respect to the eight point unknowns z = (a1, a2, a3, a1', a2', a3', phi, phi') and printed as
plain scalar code that numba compiles. Run after changing a formula:

    python scripts/generate_kernels.py
"""

from __future__ import annotations

import pathlib

import sympy as sp
from sympy.printing.precedence import PRECEDENCE
from sympy.printing.pycode import PythonCodePrinter

OUT = pathlib.Path(__file__).resolve().parents[1] / "ropekit" / "fem" / "_kernels.py"


def cross(x, y):
    return sp.Matrix([x[1] * y[2] - x[2] * y[1], x[2] * y[0] - x[0] * y[2], x[0] * y[1] - x[1] * y[0]])


def frame_vectors(a, phi, p):
    """î2, î3 from the pole p, then i2, i3 turned by phi about i1 (DESIGN.md, section 2)."""
    n = sp.sqrt(a.dot(a))
    pa = p.dot(a)
    m = sp.sqrt(n**2 - pa**2)  # |p x a| for a unit pole
    c2 = cross(p, a) / m
    c3 = (p * n**2 - a * pa) / (n * m)
    i2 = sp.cos(phi) * c2 + sp.sin(phi) * c3
    i3 = -sp.sin(phi) * c2 + sp.cos(phi) * c3
    return n, pa, i2, i3


def strains(z, k, p):
    """(e, rho1, rho2, rho3) of Eq. 3 and 5-6 with a pole p fixed in reference components."""
    a = sp.Matrix(z[0:3])
    b = sp.Matrix(z[3:6])
    phi, dphi = z[6], z[7]
    n, pa, i2, i3 = frame_vectors(a, phi, p)
    e = n - 1
    rho1 = dphi + k.dot(a) / n + pa * p.dot(cross(a, b)) / (n * (n**2 - pa**2))
    bend = (b + cross(k, a)) / n
    rho2 = -i3.dot(bend)
    rho3 = i2.dot(bend)
    return [e, rho1, rho2, rho3]


def rotation_jacobian(zn, p):
    """d(theta1, theta2, theta3)/d(a1, a2, a3, phi): virtual rotations about (i1, i2, i3), Eq. 9."""
    a = sp.Matrix(zn[0:3])
    phi = zn[3]
    n, pa, i2, i3 = frame_vectors(a, phi, p)
    m2 = n**2 - pa**2
    # dtheta1 = dphi + (p.a) p.(a x da) / (n m2), the pole's share of the roll; p.(a x da) = da.(p x a)
    d_theta1 = [pa * cross(p, a)[j] / (n * m2) for j in range(3)] + [sp.Integer(1)]
    d_theta2 = [-i3[j] / n for j in range(3)] + [sp.Integer(0)]
    d_theta3 = [i2[j] / n for j in range(3)] + [sp.Integer(0)]
    return sp.Matrix([d_theta1, d_theta2, d_theta3]), i2, i3, a / n


def _signature(name, args, doc):
    """The decorator, definition and docstring lines of a generated kernel."""
    return ["@njit(cache=True, nogil=True, error_model=\"numpy\")", f"def {name}({', '.join(args)}):",
            f'    """{doc}"""']


def emit(name, args, outputs, doc, returns=None):
    """Print a numba function computing the flattened output expressions with CSE (and
    returning `returns`, when given)."""
    flat = []
    targets = []
    for out_name, expr_list in outputs:
        for idx, expr in expr_list:
            targets.append(f"{out_name}[{idx}]")
            flat.append(expr)
    if returns is not None:
        targets.append("return")
        flat.append(returns)
    repl, reduced = sp.cse(flat, symbols=sp.numbered_symbols("x"), optimizations="basic")
    printer = PythonCodePrinter({"standard": "python3"})
    lines = _signature(name, args, doc)
    for sym, expr in repl:
        lines.append(f"    {sym} = {printer.doprint(expr)}")
    for tgt, expr in zip(targets, reduced):
        sep = " " if tgt == "return" else " = "
        lines.append(f"    {tgt}{sep}{printer.doprint(expr)}")
    return "\n".join(lines).replace("math.", "")


LANES = 16
"""Points evaluated together by the lane kernels (one per SIMD lane of a few vector registers)."""


class LanePrinter(PythonCodePrinter):
    """Prints powers as products, square roots and reciprocals: a pow call keeps LLVM from
    vectorizing the loop over lanes."""

    def _print_Pow(self, expr, rational=False):
        base, exp = expr.base, expr.exp
        if not (exp.is_Rational and exp.q in (1, 2)) or exp == 0:
            return super()._print_Pow(expr, rational)
        b = self.parenthesize(base, PRECEDENCE["Pow"])
        whole = abs(int(exp.p)) // int(exp.q)
        factors = [b] * whole + ([f"sqrt({self._print(base)})"] if exp.q == 2 else [])
        product = factors[0] if len(factors) == 1 else f"({'*'.join(factors)})"
        return product if exp > 0 else f"(1/{product})"


def emit_lanes(name, inputs, outputs, doc, returns=None, substitutions=None):
    """Print a numba function evaluating the output expressions for n <= LANES points at once:
    input row r of point l at I[r * LANES + l], `inputs` the symbols of the rows in order; output
    row r at O[r * LANES + l], `outputs` [(row, expression)], and `returns` in the row after
    the last. The rows' fixed stride lets LLVM vectorize the loop over the points (with strides
    known only at run time it must check every pair of rows for overlap, and gives up).
    `substitutions` maps expressions to input symbols (cos phi and sin phi, which the caller
    computes: a call to them would keep the loop scalar)."""
    rows = [row for row, _ in outputs]
    flat = [expr for _, expr in outputs]
    if returns is not None:
        rows.append(max(rows) + 1)
        flat.append(returns)
    if substitutions:
        flat = [sp.sympify(e).subs(substitutions) for e in flat]
    used = set().union(*(sp.sympify(e).free_symbols for e in flat))
    repl, reduced = sp.cse(flat, symbols=sp.numbered_symbols("x"), optimizations="basic")
    printer = LanePrinter({"standard": "python3"})
    lines = _signature(name, ["I", "O", "n"], doc) + ["    for l in range(n):"]
    for r, symbol in enumerate(inputs):
        if symbol in used:
            lines.append(f"        {symbol} = I[{r * LANES} + l]")
    for sym, expr in repl:
        lines.append(f"        {sym} = {printer.doprint(expr)}")
    for row, expr in zip(rows, reduced):
        lines.append(f"        O[{row * LANES} + l] = {printer.doprint(expr)}")
    return "\n".join(lines).replace("math.", "")


def main() -> None:
    zs = sp.symbols("z0:8", real=True)
    ks = sp.symbols("k0:3", real=True)
    ps = sp.symbols("p0:3", real=True)
    z = list(zs)
    k = sp.Matrix(ks)
    p = sp.Matrix(ps)
    unpack = [
        "    z0, z1, z2, z3, z4, z5, z6, z7 = z[0], z[1], z[2], z[3], z[4], z[5], z[6], z[7]",
        "    k0, k1, k2 = k[0], k[1], k[2]",
        "    p0, p1, p2 = p[0], p[1], p[2]",
    ]
    eps = strains(z, k, p)
    eps_out = list(enumerate(eps))
    jac = [[sp.diff(s, zs[j]) for j in range(8)] for s in eps]
    jac_out = [(f"{i}, {j}", jac[i][j]) for i in range(4) for j in range(8)]
    # without Hessians: the strains a bake reports at sample points
    grad_src = emit(
        "strain_grad",
        ["z", "k", "p", "eps", "jac"],
        [("eps", eps_out), ("jac", jac_out)],
        "Strains (e, rho1, rho2, rho3) at a point and their gradient (4, 8) with respect to "
        "z = (a, a', phi, phi'). Eq. 3, 5-6.",
    )
    grad_src = grad_src.replace('"""\n', '"""\n' + "\n".join(unpack) + "\n", 1)

    # The energy density (Eq. 13) and its derivatives as ONE expression set: weighting the
    # strains' Hessians by the stresses inside the generated code lets the common-subexpression
    # pass share them, and the Hessian entries that vanish (e depends on a alone, rho1 is linear
    # in a' and phi') are never computed or summed.
    ns = sp.symbols("n0:3", real=True)
    stiff = sp.symbols("s0:4", real=True)
    res = [eps[0]] + [eps[i] - ns[i - 1] for i in range(1, 4)]
    psi = sum(stiff[i] * res[i] ** 2 for i in range(4)) / 2
    grad = [sum(stiff[i] * res[i] * jac[i][j] for i in range(4)) for j in range(8)]
    # the axial force weighting e's own Hessian is an argument, `tension`: EA e for the exact
    # tangent, or the force of the linearized strain for Newton's mixed iterates (element.py)
    tension = sp.Symbol("tension", real=True)
    weight = [tension] + [stiff[i] * res[i] for i in range(1, 4)]
    hess = {(j, m): sum(stiff[i] * jac[i][j] * jac[i][m] + weight[i] * sp.diff(jac[i][j], zs[m]) for i in range(4))
            for j in range(8) for m in range(j, 8)}
    grad_out = [(j, grad[j]) for j in range(8)]

    # Evaluated for LANES points at once (element.py's kernel): rows of I are z, k, kn, p, s,
    # tension, cos(phi), sin(phi); rows of O the gradient, the Hessian (both triangles, row
    # 8 + 8 j + m) and the energy
    cos_phi, sin_phi = sp.symbols("c6 s6", real=True)
    lane_inputs = [*zs, *ks, *ns, *ps, *stiff, tension, cos_phi, sin_phi]
    trig = {sp.cos(zs[6]): cos_phi, sp.sin(zs[6]): sin_phi}
    lane_hess = [(8 + 8 * j + m, hess[(min(j, m), max(j, m))]) for j in range(8) for m in range(8)]
    energy_lanes_src = emit_lanes(
        "energy_jet_lanes", lane_inputs, grad_out + lane_hess,
        "Energy density psi [J/m] (Eq. 13) at n <= LANES points of reference curvatures k and "
        "natural curvatures kn [1/m], stiffnesses s = (EA, GJ, EI2, EI3), with dpsi/dz (8,) and "
        "d2psi/dz2 (8, 8, both triangles), z = (a, a', phi, phi'), and `tension` [N] in place of "
        "EA e where it weights the Hessian of e (the exact Hessian for tension = EA e); rows of I "
        "and O as emit_lanes in scripts/generate_kernels.py lays them out. Eq. 3, 5-6, 13.",
        returns=psi, substitutions=trig)
    grad_lanes_src = emit_lanes(
        "energy_grad_lanes", lane_inputs, grad_out,
        "energy_jet_lanes without the Hessian: psi (row 8 of O) and dpsi/dz (rows 0-7).",
        returns=psi, substitutions=trig)

    # Generalized nodal forces of a point moment (dead: fixed global axis; follower: fixed
    # section components) conjugate to the node's (a1, a2, a3, phi), and their derivatives.
    zn = sp.symbols("y0:4", real=True)
    ms = sp.symbols("m0:3", real=True)
    jt, i2, i3, i1 = rotation_jacobian(list(zn), p)
    mvec = sp.Matrix(ms)
    dead_m = sp.Matrix([mvec.dot(i1), mvec.dot(i2), mvec.dot(i3)])
    outs = {}
    for kind, mm in (("dead", dead_m), ("follower", mvec)):
        gen = jt.T * mm
        g_out = [(j, gen[j]) for j in range(4)]
        d_out = [(f"{j}, {m}", sp.diff(gen[j], zn[m])) for j in range(4) for m in range(4)]
        src = emit(
            f"moment_{kind}_jet",
            ["y", "p", "m", "gen", "dgen"],
            [("gen", g_out), ("dgen", d_out)],
            f"Generalized force (4,) of a {kind} point moment on a node's (a1, a2, a3, phi) and its "
            "Jacobian (4, 4). m: moment in reference components (dead) or section components "
            "(follower). Virtual rotations of Eq. 9.",
        )
        src = src.replace(
            '"""\n',
            '"""\n    y0, y1, y2, y3 = y[0], y[1], y[2], y[3]\n    p0, p1, p2 = p[0], p[1], p[2]\n'
            "    m0, m1, m2 = m[0], m[1], m[2]\n",
            1,
        )
        outs[kind] = src

    # The pole's share of the roll, w(a, p) with dtheta1 = dphi + w . da (Eq. 9), and dw/da:
    # what converts a node's phi between the charts of two poles (fem/chart.py).
    avec = sp.Matrix(sp.symbols("a0:3", real=True))
    n = sp.sqrt(avec.dot(avec))
    pa = p.dot(avec)
    w = pa * cross(p, avec) / (n * (n**2 - pa**2))
    roll_src = emit(
        "roll_rate_jet",
        ["a", "p", "w", "dw"],
        [("w", [(j, w[j]) for j in range(3)]),
         ("dw", [(f"{j}, {m}", sp.diff(w[j], avec[m])) for j in range(3) for m in range(3)])],
        "The pole's share of the roll rate about i1, w (3,) with dtheta1 = dphi + w . da, and its "
        "Jacobian dw/da (3, 3), for the tangent a and the unit pole p (reference components).",
    )
    roll_src = roll_src.replace(
        '"""\n', '"""\n    a0, a1, a2 = a[0], a[1], a[2]\n    p0, p1, p2 = p[0], p[1], p[2]\n', 1)

    header = (
        '"""GENERATED by scripts/generate_kernels.py: do not edit by hand.\n\n'
        "Closed-form energy and strain jets of the paper's beam (Eq. 3, 5-6, 13) and point-moment\n"
        'load jets, differentiated symbolically and compiled by numba."""\n\n'
        "from math import cos, sin, sqrt\n\n"
        "from numba import njit\n\n"
        f"LANES = {LANES}\n"
        '"""Points evaluated together by the lane kernels (energy_jet_lanes, energy_grad_lanes)."""\n\n\n'
    )
    OUT.write_text(header + energy_lanes_src + "\n\n\n" + grad_lanes_src + "\n\n\n" + grad_src + "\n\n\n" + outs["dead"] + "\n\n\n" + outs["follower"] + "\n\n\n"
                   + roll_src + "\n")
    print(f"wrote {OUT} ({len(OUT.read_text().splitlines())} lines)")


if __name__ == "__main__":
    main()
