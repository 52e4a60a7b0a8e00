"""Manipulability (report Sect. 3): the measure w(q) and the velocity / force manipulability ellipsoids.

Velocity ellipsoid: v^T (J J^T)^{-1} v = 1, principal axes the left singular vectors u_i of J, semi-axes σ_i.
Force ellipsoid: γ^T (J J^T) γ = 1, the same axes, semi-axes 1/σ_i (kineto-static duality).
``task="planar"`` uses the 2×2 block of J_A for (x, y) and (θ1, θ2), the report's choice, where
w = √det(J J^T) = a1 a2 |sin θ2|; ``task="full"`` uses the whole 4×4 J_A.

``python -m scara_gym.manipulability`` prints the report's six configurations (Figs. 3.2–3.7) with w1…w6.
"""

from __future__ import annotations

import math
from typing import Literal, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from scara_gym.kinematics import jacobian
from scara_gym.params import ScaraParams

Task = Literal["planar", "full"]

#: The six configurations of the report's Figs. 3.2–3.7.
REPORT_CONFIGURATIONS: tuple[tuple[float, float, float, float], ...] = (
    (1.3 * math.pi / 3, 2.6 * math.pi / 3, 0.5, 0.0),
    (math.pi / 3, 2 * math.pi / 3, 0.5, 0.0),
    (math.pi / 6, -math.pi / 3, 0.8, 0.0),
    (math.pi / 12, math.pi / 6, 0.8, 0.0),
    (math.pi / 20, -math.pi / 10, 0.8, 0.0),
    (math.pi / 30, -math.pi / 15, 0.7, 0.0),
)


class Ellipsoid(NamedTuple):
    """Principal directions (columns of ``axes``) and semi-axis lengths of a manipulability ellipsoid."""

    axes: np.ndarray
    semi_axes: np.ndarray


def task_jacobian(q: ArrayLike, params: ScaraParams, task: Task = "planar") -> np.ndarray:
    """J for the chosen task: the (x, y)×(θ1, θ2) block of J_A, or J_A itself (stacked for ``q`` of shape (N, 4))."""
    J = jacobian(q, params)
    if task == "planar":
        return J[..., :2, :2]
    if task == "full":
        return J
    raise ValueError(f"task must be 'planar' or 'full', got {task!r}")


def measure(q: ArrayLike, params: ScaraParams, task: Task = "planar") -> float | np.ndarray:
    """w(q) = √det(J J^T) (for the SCARA = a1 a2 |sin θ2| on either task); for ``q`` of shape (N, 4) the N values."""
    J = task_jacobian(q, params, task)
    w = np.sqrt(np.maximum(0.0, np.linalg.det(J @ np.swapaxes(J, -1, -2))))
    return w if np.ndim(q) == 2 else float(w)


def velocity_ellipsoid(q: ArrayLike, params: ScaraParams, task: Task = "planar") -> Ellipsoid:
    """Velocity manipulability ellipsoid: axes u_i, semi-axes σ_i (decreasing)."""
    u, s, _ = np.linalg.svd(task_jacobian(q, params, task))
    return Ellipsoid(u, s)


def force_ellipsoid(q: ArrayLike, params: ScaraParams, task: Task = "planar") -> Ellipsoid:
    """Force manipulability ellipsoid: the same axes, semi-axes 1/σ_i (``inf`` along a singular direction)."""
    u, s = velocity_ellipsoid(q, params, task)
    with np.errstate(divide="ignore"):
        return Ellipsoid(u, np.where(s > 0, 1.0 / np.where(s > 0, s, 1.0), np.inf))


def report_table(params: ScaraParams | None = None) -> str:
    """A markdown table of w at the report's six configurations with the ellipsoids' semi-axes."""
    p = params or ScaraParams()
    rows = ["| # | θ1 [rad] | θ2 [rad] | d3 [m] | θ4 [rad] | w | velocity semi-axes | force semi-axes |",
            "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for i, q in enumerate(REPORT_CONFIGURATIONS, 1):
        v, f = velocity_ellipsoid(q, p).semi_axes, force_ellipsoid(q, p).semi_axes
        rows.append(f"| {i} | {q[0]:.4f} | {q[1]:.4f} | {q[2]:.2f} | {q[3]:.2f} | {measure(q, p):.4f} | "
                    f"{v[0]:.4f}, {v[1]:.4f} | {f[0]:.4f}, {f[1]:.4f} |")
    return "\n".join(rows)


if __name__ == "__main__":
    print("Manipulability at the report's six configurations (Figs. 3.2-3.7), planar task (x, y):\n")
    print(report_table())
