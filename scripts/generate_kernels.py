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
    lines = [
        "@njit(cache=True, nogil=True, error_model=\"numpy\")",
        f"def {name}({', '.join(args)}):",
        f'    """{doc}"""',
    ]
    for sym, expr in repl:
        lines.append(f"    {sym} = {printer.doprint(expr)}")
    for tgt, expr in zip(targets, reduced):
        sep = " " if tgt == "return" else " = "
        lines.append(f"    {tgt}{sep}{printer.doprint(expr)}")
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
    hess = [(f"{j}, {m}", sum(stiff[i] * jac[i][j] * jac[i][m] + weight[i] * sp.diff(jac[i][j], zs[m])
                               for i in range(4)))
            for j in range(8) for m in range(j, 8)]
    energy_unpack = "\n".join(unpack + ["    n0, n1, n2 = kn[0], kn[1], kn[2]",
                                         "    s0, s1, s2, s3 = s[0], s[1], s[2], s[3]"]) + "\n"
    grad_out = [(j, grad[j]) for j in range(8)]
    energy_src = emit(
        "energy_jet",
        ["z", "k", "kn", "p", "s", "tension", "grad", "hess"],
        [("grad", grad_out), ("hess", hess)],
        "Energy density psi [J/m] (Eq. 13) at a point of reference curvatures k and natural "
        "curvatures kn [1/m], stiffnesses s = (EA, GJ, EI2, EI3); writes dpsi/dz (8,) and the "
        "upper triangle of d2psi/dz2 (8, 8), z = (a, a', phi, phi'), with `tension` [N] in place "
        "of EA e where it weights the Hessian of e (the exact Hessian for tension = EA e). "
        "Eq. 3, 5-6, 13.",
        returns=psi,
    ).replace('"""\n', '"""\n' + energy_unpack, 1)
    energy_grad_src = emit(
        "energy_grad",
        ["z", "k", "kn", "p", "s", "grad"],
        [("grad", grad_out)],
        "energy_jet without the Hessian: psi [J/m], and dpsi/dz (8,) written into grad.",
        returns=psi,
    ).replace('"""\n', '"""\n' + energy_unpack, 1)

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
        "from numba import njit\n\n\n"
    )
    OUT.write_text(header + energy_src + "\n\n\n" + energy_grad_src + "\n\n\n" + grad_src + "\n\n\n" + outs["dead"] + "\n\n\n" + outs["follower"] + "\n\n\n"
                   + roll_src + "\n")
    print(f"wrote {OUT} ({len(OUT.read_text().splitlines())} lines)")


if __name__ == "__main__":
    main()
