"""Path shapes of the ``[test_path]`` table: the nodes of a segment, a polyline or a circular arc.

Every shape is given and returned in *part* coordinates (:mod:`robocal.paths` places the part in
the world): points ``[x, y, z]`` in m, angles in rad (see :mod:`robocal.conventions`). Each
function returns the nodes as a read-only float64 array of shape (nodes, 3), m, first node first;
bad input raises :class:`~robocal.errors.InvalidInput` saying what was wrong and what is valid.
No shape gives more than :data:`MAX_NODES` nodes.
"""

from __future__ import annotations

import math

import numpy as np

from .checks import check_count, check_matrix, check_positive, check_vector
from .errors import InvalidInput

MAX_NODES = 100_000
"""Most nodes one path may have (``nodes``, the nodes a ``spacing`` gives, a polyline's points,
a CSV file's lines): each node is a test pose (an IK solve, and rows that every candidate's
evaluation visits), so more is refused before anything is allocated."""


def segment(start, end, nodes: int) -> np.ndarray:
    """``nodes`` points equally spaced from ``start`` to ``end`` (both included), (nodes, 3), m."""
    a = check_vector(start, 3, "start ([x, y, z], m)")
    b = check_vector(end, 3, "end ([x, y, z], m)")
    nodes = check_count(nodes, "nodes", minimum=2, maximum=MAX_NODES)
    if np.linalg.norm(b - a) == 0:
        raise InvalidInput(f"start and end are the same point {a.tolist()}; give distinct points")
    return _readonly(a + np.linspace(0.0, 1.0, nodes)[:, None] * (b - a))


def polyline(points, nodes: int | None = None, spacing: float | None = None) -> np.ndarray:
    """Nodes along the polyline through ``points`` (k, 3), m.

    With ``nodes``: that many nodes equally spaced along the length, both ends included. With
    ``spacing`` (m): every segment split into equal parts no longer than ``spacing``, corners
    included. With neither: the points are the nodes.
    """
    P = check_matrix(points, 3, "points (one [x, y, z] per corner, m)")
    if P.shape[0] < 2:
        raise InvalidInput(f"points must hold at least 2 corners, got {P.shape[0]}")
    lengths = np.linalg.norm(np.diff(P, axis=0), axis=1)
    if np.any(lengths == 0):
        k = int(np.argmax(lengths == 0))
        raise InvalidInput(f"points[{k + 1}] repeats points[{k}] = {P[k].tolist()}; remove it")
    if nodes is not None and spacing is not None:
        raise InvalidInput("give either nodes or spacing for a polyline, not both")
    if nodes is not None:
        nodes = check_count(nodes, "nodes", minimum=2, maximum=MAX_NODES)
        s = np.concatenate([[0.0], np.cumsum(lengths)])
        t = np.linspace(0.0, s[-1], nodes)
        return _readonly(np.column_stack([np.interp(t, s, P[:, k]) for k in range(3)]))
    if spacing is not None:
        spacing = check_positive(spacing, "spacing (m)")
        counts = [max(1, math.ceil(length / spacing - 1e-9)) for length in lengths]
        if 1 + sum(counts) > MAX_NODES:
            raise InvalidInput(f"spacing = {spacing:g} m gives {1 + sum(counts)} nodes along the "
                               f"{float(np.sum(lengths)):g} m polyline, more than the supported "
                               f"{MAX_NODES}; raise spacing")
        out = [P[:1]]
        for a, b, parts in zip(P[:-1], P[1:], counts):
            out.append(a + np.linspace(0.0, 1.0, parts + 1)[1:, None] * (b - a))
        return _readonly(np.concatenate(out))
    return P


def arc(center, start, normal, sweep: float, nodes: int) -> np.ndarray:
    """``nodes`` points on a circular arc, equally spaced, both ends included, (nodes, 3), m.

    The circle has centre ``center`` and axis ``normal``; the arc begins at ``start`` (radius =
    its distance from the centre, ``start - center`` perpendicular to ``normal``) and turns by
    ``sweep`` rad about ``normal`` (right-hand rule; negative turns clockwise), 0 < |sweep| <= 2 pi.
    """
    c = check_vector(center, 3, "center ([x, y, z], m)")
    s = check_vector(start, 3, "start ([x, y, z], m)")
    a = check_vector(normal, 3, "normal ([nx, ny, nz])")
    nodes = check_count(nodes, "nodes", minimum=2, maximum=MAX_NODES)
    if np.linalg.norm(a) == 0:
        raise InvalidInput("normal must be a nonzero vector (the axis of the circle)")
    a = a / np.linalg.norm(a)
    u = s - c
    radius = float(np.linalg.norm(u))
    if radius == 0:
        raise InvalidInput("start equals center: the arc would have radius 0")
    if abs(float(u @ a)) > 1e-6 * radius:
        raise InvalidInput(
            f"start - center = {u.tolist()} must be perpendicular to normal {a.tolist()}; its "
            f"component along normal is {float(u @ a):.6g} m (move start into the circle's plane)"
        )
    try:
        sweep = float(sweep)
    except (TypeError, ValueError) as err:
        raise InvalidInput(f"sweep must be an angle in rad, got {sweep!r}") from err
    if not (math.isfinite(sweep) and 0 < abs(sweep) <= 2 * math.pi + 1e-12):
        raise InvalidInput(f"sweep must satisfy 0 < |sweep| <= 2 pi (rad), got {sweep!r}")
    theta = np.linspace(0.0, sweep, nodes)[:, None]
    return _readonly(c + np.cos(theta) * u + np.sin(theta) * np.cross(a, u))


def _readonly(arr):
    if arr is None:
        return None
    arr = np.array(arr, dtype=float)
    arr.setflags(write=False)
    return arr


__all__ = ["MAX_NODES", "arc", "polyline", "segment"]
