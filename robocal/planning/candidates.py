"""The candidate pool: experiments the exchange algorithm chooses from.

Configurations are drawn inside the joint limits from a scrambled Sobol sequence (seeded) and
kept where every constraint of the problem holds (:mod:`robocal.constraints`), or given by the
user (``candidates``: taught poses, checked against the limits and the constraints). For
models that use a wrench each configuration is paired with calibration forces: directions spread
evenly on the sphere (a Fibonacci lattice, randomly rotated by the seed) at the largest allowed
magnitude, and for combined calibration one unloaded (zero-force) measurement as well. A
calibration wrench is a pure force at the load point: ``[fx, fy, fz, 0, 0, 0]``. With hung
weights (:class:`robocal.loads.HungWeights`) each configuration is paired with each mass instead
(its weight and the moment of its offset centre of mass, :mod:`robocal.loads`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.stats import qmc

from ..checks import check_matrix
from ..constraints import Constraint, clearance_heights, first_violation
from ..criteria import whiten
from ..errors import InvalidInput
from ..loads import FreeForce, Load, sphere_directions
from ..models import IdentificationModel
from ..models.kinematics import chain_kinematics
from ..progress import tick
from ..robot import Robot
from .visibility import AnyTargetSeen, mask_rows, seen_candidates, stations_seen

OVERDRAW = 8
"""With constraints, this many times more Sobol configurations are drawn than kept."""


@dataclass(frozen=True)
class CandidatePool:
    """N candidate experiments and their scaled, whitened rows.

    Attributes:
        q: configuration of each candidate, (N, n), rad or m.
        wrench_world: calibration wrench of each candidate, (N, 6), N and N·m.
        rows: scaled, whitened identification rows ``B~`` of each candidate, (N, rows, p);
            the rows of targets the tracker does not see are zero.
        visible: which station sees which target at each candidate, (N, s, k) bool, or None
            (no tracker: every target measured).
    """

    q: np.ndarray
    wrench_world: np.ndarray
    rows: np.ndarray
    visible: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.q)


def sobol_configurations(lower: np.ndarray, upper: np.ndarray, count: int,
                         rng: np.random.Generator) -> np.ndarray:
    """``count`` low-discrepancy configurations inside [lower, upper], shape (count, n)."""
    sampler = qmc.Sobol(d=len(lower), scramble=True, seed=rng)
    m = int(np.ceil(np.log2(max(count, 2))))
    points = sampler.random_base2(m)[:count]
    return lower + (upper - lower) * points


def wrap_revolute(q: np.ndarray, lower: np.ndarray, upper: np.ndarray, kinds) -> np.ndarray:
    """Configurations with every revolute angle moved into [-pi, pi) where the joint allows it:
    on joints that turn more than a full circle (+-350 deg wrists) q and q +- 2 pi are the same
    pose, and a pool holding both would offer the same measurement twice."""
    q = np.array(q, dtype=float)
    for k, kind in enumerate(kinds):
        if kind != "prismatic" and lower[k] <= -np.pi and upper[k] >= np.pi:
            q[:, k] = (q[:, k] + np.pi) % (2 * np.pi) - np.pi
    return q


def build_pool(model: IdentificationModel, configurations: int, force_directions: int,
               force_max: float, row_sigma: np.ndarray, rng: np.random.Generator,
               zero_force: bool | None = None, constraints: tuple[Constraint, ...] = (),
               candidates: np.ndarray | None = None, loads: Load | None = None,
               line_of_sight=None) -> CandidatePool:
    """Candidates for ``model``: configurations times force directions.

    Args:
        configurations: number of Sobol configurations (ignored with ``candidates``).
        force_directions: directions per configuration (ignored for geometric models).
        force_max: calibration force magnitude, N.
        row_sigma: noise of each measurement row (m or rad).
        rng: the seeded generator of every draw (Sobol scrambling, force directions).
        zero_force: also add an unloaded measurement per configuration (default: combined models).
        constraints: only configurations where every constraint holds are kept: of
            ``OVERDRAW * configurations`` Sobol draws, the first ``configurations`` feasible ones.
        candidates: user configurations (N, n), rad or m, used as they are instead of a Sobol
            draw; each must lie within the joint limits and satisfy every constraint.
        loads: how the cell loads the arm (:mod:`robocal.loads`); None: a free force of
            ``force_max`` in ``force_directions`` directions.
        line_of_sight: the laser tracker (:class:`robocal.cell.LineOfSight`): configurations
            where no station sees a target are left out (a user's too), and the rows of hidden
            targets are zero (:mod:`robocal.planning.visibility`).

    Raises:
        InvalidInput: no Sobol configuration satisfies the constraints, or a user configuration
            is outside the limits or violates a constraint (its row index is named).
    """
    robot = model.robot
    constraints = tuple(constraints)
    filters = constraints + ((AnyTargetSeen(line_of_sight),) if line_of_sight else ())
    if candidates is not None:
        qs = check_candidates(robot, candidates, constraints)
        if line_of_sight is not None:
            qs = seen_candidates(line_of_sight, robot, qs)
        kin = chain_kinematics(robot, qs)
    elif not filters:
        qs = _draw(robot, configurations, rng)
        kin = chain_kinematics(robot, qs)
    else:
        qs = _draw(robot, OVERDRAW * configurations, rng)
        ok = _first_feasible(robot, qs, filters, configurations)
        if ok.size == 0:
            raise InvalidInput(
                f"no configuration of {robot.name} keeps "
                + " and ".join(c.requirement() for c in filters)
                + f" (of {len(qs)} drawn inside the joint limits); relax [cell] (floor, "
                "clearance, joint_margin)")
        qs = qs[ok]
        kin = chain_kinematics(robot, qs)
    visible = None if line_of_sight is None else line_of_sight.check(robot, qs).visible
    per_station = getattr(model, "per_station", False)
    if per_station:
        stations_seen(visible, line_of_sight)
    if not model.uses_wrench:
        wrench = np.zeros((len(qs), 6))
        rows = mask_rows(model.rows(qs, wrench, kin=kin), visible, per_station)
        return _pool(qs, wrench, rows, row_sigma, model.column_scale, visible)
    loads = FreeForce(force_max, force_directions) if loads is None else loads
    unloaded = zero_force if zero_force is not None else model.kind == "combined"
    wrenches = loads.candidate_wrenches(kin.tool_rotation_world, rng, unloaded)  # (N, c, 6)
    n_f = wrenches.shape[1]
    q_all = np.repeat(qs, n_f, axis=0)
    wrench = wrenches.reshape(-1, 6)
    kin_all = _repeat_kinematics(kin, n_f)
    visible = None if visible is None else np.repeat(visible, n_f, axis=0)
    rows = mask_rows(model.rows(q_all, wrench, kin=kin_all), visible, per_station)
    return _pool(q_all, wrench, rows, row_sigma, model.column_scale, visible)


def _first_feasible(robot: Robot, qs: np.ndarray, constraints: tuple[Constraint, ...],
                    count: int) -> np.ndarray:
    """Indices of the first ``count`` rows of ``qs`` that satisfy every constraint. The rows are
    checked a block of ``count`` at a time, each constraint only on the rows the previous ones
    kept, and the search stops once enough are found (collision checks are costly)."""
    found: list[np.ndarray] = []
    total = 0
    for start in range(0, len(qs), count):
        idx = np.arange(start, min(start + count, len(qs)))
        for c in constraints:
            if idx.size:
                idx = idx[c.feasible(robot, qs[idx])]
        found.append(idx)
        total += idx.size
        tick("configuration", min(total, count), count)
        if total >= count:
            break
    return np.concatenate(found)[:count] if found else np.zeros(0, dtype=int)


def _draw(robot: Robot, count: int, rng: np.random.Generator) -> np.ndarray:
    qs = sobol_configurations(robot.lower, robot.upper, count, rng)
    return wrap_revolute(qs, robot.lower, robot.upper, robot.joint_kinds)


def check_candidates(robot: Robot, candidates, constraints: tuple[Constraint, ...] = ()
                     ) -> np.ndarray:
    """User configurations as a clean (N, n) float array (rad or m), checked against the joint
    limits and every constraint.

    Raises:
        InvalidInput: wrong shape, a non-finite value, a value outside the limits or a violated
            constraint; the message names the row index (from 0), the joint or the constraint.
    """
    qs = check_matrix(candidates, robot.dof,
                      f"candidate configurations (one column per joint of {list(robot.joint_names)})")
    if len(qs) == 0:
        raise InvalidInput("candidate configurations: no configuration given")
    outside = (qs < robot.lower) | (qs > robot.upper)
    if outside.any():
        i, k = (int(a[0]) for a in np.nonzero(outside))
        raise InvalidInput(
            f"candidate configuration {i} (row index from 0): joint {robot.joint_names[k]!r} = "
            f"{qs[i, k]:.6g} is outside its limits [{robot.lower[k]:.6g}, {robot.upper[k]:.6g}]")
    bad = first_violation(constraints, robot, qs)
    if bad is not None:
        raise InvalidInput(f"candidate configuration {bad.row} (row index from 0) "
                           + bad.describe())
    qs = qs.copy()
    qs.setflags(write=False)
    return qs


def _repeat_kinematics(kin, times: int):
    from dataclasses import replace

    return replace(kin, **{f: np.repeat(getattr(kin, f), times, axis=0) for f in (
        "q", "point_position_world", "point_jacobian_world", "joint_origin_world",
        "joint_rotation_world", "tool_rotation_world")})


def _pool(q, wrench, rows, row_sigma, scale, visible=None) -> CandidatePool:
    scaled = whiten(rows, row_sigma, scale)
    for a in (q, wrench, scaled) + (() if visible is None else (visible,)):
        a.setflags(write=False)
    return CandidatePool(q, wrench, scaled, visible)


__all__ = ["CandidatePool", "OVERDRAW", "build_pool", "check_candidates", "clearance_heights",
           "sobol_configurations", "sphere_directions", "wrap_revolute"]
