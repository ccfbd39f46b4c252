"""Observed convergence rates: least-squares log-log slopes and a printed table."""

from __future__ import annotations

import numpy as np


def fitted_rate(elements, errors) -> float:
    """Slope p of log(error) = c - p log(elements), by least squares over all meshes."""
    x = np.log(np.asarray(elements, dtype=float))
    y = np.log(np.asarray(errors, dtype=float))
    return float(-np.polyfit(x, y, 1)[0])


def local_rates(elements, errors) -> np.ndarray:
    """Rates between successive meshes, log(e_i / e_{i+1}) / log(n_{i+1} / n_i)."""
    n = np.asarray(elements, dtype=float)
    e = np.asarray(errors, dtype=float)
    return np.log(e[:-1] / e[1:]) / np.log(n[1:] / n[:-1])


def print_table(title: str, elements, columns: dict) -> None:
    """A convergence table: one row per mesh, each column's errors and local rates."""
    print(f"\n{title}")
    header = f"{'elements':>9}" + "".join(f"{name:>14}{'rate':>7}" for name in columns)
    print(header)
    rates = {name: local_rates(elements, errs) for name, errs in columns.items()}
    for i, n in enumerate(elements):
        row = f"{n:>9d}"
        for name, errs in columns.items():
            rate = f"{rates[name][i - 1]:7.2f}" if i > 0 else f"{'':>7}"
            row += f"{errs[i]:14.3e}{rate}"
        print(row)
    print(f"{'fitted':>9}" + "".join(f"{'':>14}{fitted_rate(elements, errs):7.2f}" for errs in columns.values()))
