"""The identification model interface: the matrix B of eq. (7) of the reference paper.

For one experiment (configuration q and wrench W) a model gives B, the linear map from the errors
of its identified parameters to the measured deviations: ``delta_measurement = B @ delta_X``. For a
test pose it gives B0, the map to the position error of the working tool point (eq. 11-12).

A model is composed of parameter blocks (:mod:`robocal.models.blocks`: geometric errors, joint
compliances) that give each tool point's world-aligned deviation ``[dp; dtheta]`` per parameter
(:meth:`IdentificationModel.deviation`); its measurement (:mod:`robocal.measurements`) turns the
deviations into measured rows and may add parameters of its own (a distance sensor's pivot).

Every model starts from a *full* parameter set and reduces it to an identifiable base set on a
seeded pool of random experiments (:mod:`robocal.models.identifiability`). Rows and columns are in
physical units; ``column_scale`` holds one common scale per unit group (m, rad, rad/(N·m), m/N):
the RMS of that group's columns over the pool. It is used internally for numerics and by the
classic measures that depend on units. :meth:`IdentificationModel.apply` puts parameter values on
the robot (:mod:`robocal.models.applied`).
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from ..checks import check_matrix, check_vector
from ..errors import InvalidInput
from ..measurements import Measurement, Position, get_measurement
from ..robot import Robot
from .blocks import ParameterBlock
from .identifiability import BaseParameters, DroppedParameter, base_parameters
from .kinematics import ChainKinematics, chain_kinematics
from .parameters import Parameter, parameter

IDENTIFIABILITY_POOL = 240
"""Number of random experiments the base-parameter reduction is computed on."""


class IdentificationModel(ABC):
    """Base class of the geometric, elasto-static and combined models.

    Args:
        robot: the loaded robot.
        measurement: a :class:`~robocal.measurements.Measurement` or the name of one that needs no
            settings: ``"position"`` (3 rows per tool point) or ``"pose"`` (6 rows per tool point:
            position and orientation of the tool frame carried to the point). A distance
            measurement needs its pivot: ``Distance(pivot_world=(x, y, z))``.
        seed: seed of the identifiability pool.
        force: magnitude of the calibration forces of the identifiability pool, N (default: the
            robot's force_max, else 100 N). Only the column scales depend on it: use the force
            the experiments will apply, so that scaled compliance and geometric columns are of
            the same order (numerics, and the classic measures that depend on scaling).
        gravity: the arm's own weight loads the joints too (elasto-static and combined models:
            :mod:`robocal.models.gravity`), at experiments and test poses alike; it needs the
            URDF's link inertias. Default False: the reference paper's model.
        loads: how the experiments load the arm (:mod:`robocal.loads`); the identifiability
            pool then draws its wrenches from it (hung weights pull only straight down, so the
            compliance of a vertical axis is not identifiable). None: random force directions
            of magnitude ``force``.
    """

    kind: str = ""

    def __init__(self, robot: Robot, measurement: str | Measurement = "position", seed: int = 0,
                 force: float | None = None, gravity: bool = False, loads=None):
        self.robot = robot
        if not isinstance(gravity, bool):
            raise InvalidInput(f"gravity must be true or false, got {gravity!r}")
        self.gravity = gravity
        self.measurement: Measurement = get_measurement(measurement)
        self.seed = seed
        self.force = float(force if force is not None else (robot.force_max or 100.0))
        if not np.isfinite(self.force) or self.force <= 0:
            raise InvalidInput(f"force must be a positive number of newtons, got {force!r}")
        self.blocks: tuple[ParameterBlock, ...] = tuple(self._blocks())
        k = len(robot.tool_points)
        self.row_is_rotation = self.measurement.row_is_rotation(k)
        self.row_is_rotation.setflags(write=False)
        own = [parameter(*name.rsplit(".", 1), group, name.rsplit(".", 1)[0], 0)
               for name, group in zip(self.measurement.parameter_names,
                                      self.measurement.parameter_groups)]
        self.full_parameters: tuple[Parameter, ...] = tuple(
            p for b in self.blocks for p in b.parameters) + tuple(own)
        self.full_names = tuple(p.name for p in self.full_parameters)
        self.full_groups = tuple(p.group for p in self.full_parameters)
        rng = np.random.default_rng(seed)
        qs = robot.random_configurations(IDENTIFIABILITY_POOL, rng)
        self.loads = loads
        wrenches = np.zeros((IDENTIFIABILITY_POOL, 6))
        kin = chain_kinematics(robot, qs)
        if self.uses_wrench and loads is not None:
            wrenches = loads.random_wrenches(kin.tool_rotation_world, rng)
        elif self.uses_wrench:
            f = rng.normal(size=(IDENTIFIABILITY_POOL, 3))
            wrenches[:, :3] = self.force * f / np.linalg.norm(f, axis=1, keepdims=True)
        dev = self.deviation(kin, wrenches, rows=self._deviation_rows())
        pool = self.measurement.rows(kin.point_position_world, dev).reshape(-1, len(self.full_names))
        from threadpoolctl import threadpool_limits

        with threadpool_limits(limits=1, user_api="blas"):  # small matrices: 1 thread is faster
            self.base: BaseParameters = base_parameters(pool, self.full_names, self.full_groups)
            if self.measurement.invariance_note:
                self._explain_drops(dev)
        self._kept = np.array(self.base.kept, dtype=int)
        if not len(self._kept):
            self._refuse_empty()

    def _refuse_empty(self) -> None:
        """No parameter is identifiable: say why, and what would load or move them."""
        why = "; ".join(f"{d.name} {d.reason}" for d in self.base.dropped[:3])
        more = len(self.base.dropped) - 3
        hint = ("hung weights pull along gravity (-z in the world) and load no joint whose axis "
                "is vertical: apply a free force (loads = \"force\") or use another model"
                if getattr(self.loads, "kind", None) == "weights" else
                "check the model, the measurement and the loads the experiments can apply")
        raise InvalidInput(f"the {self.kind} model of {self.robot.name!r} identifies no parameter "
                           f"({why}{f'; and {more} more' if more > 0 else ''}): nothing can be "
                           f"calibrated; {hint}")

    def _explain_drops(self, dev: np.ndarray) -> None:
        """Add the measurement's note to the drops a position measurement would not make.

        A dropped parameter is a combination of the kept ones for this measurement; when the
        position rows of the same experiments cannot write it as a combination of the same kept
        parameters, the measurement (not the robot) is why it is not identified. The
        measurement's own parameters always carry the note.
        """
        p_blocks = dev.shape[-1]
        position = Position().rows(None, dev).reshape(-1, p_blocks)
        rms = np.sqrt(np.mean(position**2, axis=0))
        rms[rms == 0] = 1.0
        scaled = position / rms
        kept = [i for i in self.base.kept if i < p_blocks]
        index = {n: i for i, n in enumerate(self.full_names)}
        dropped = []
        for d in self.base.dropped:
            i = index[d.name]
            note = i >= p_blocks
            if not note and d.reason.startswith("linear combination"):
                coef, *_ = np.linalg.lstsq(scaled[:, kept], scaled[:, i], rcond=None)
                residual = np.linalg.norm(scaled[:, kept] @ coef - scaled[:, i])
                note = residual > 1e-6 * np.linalg.norm(scaled[:, i])
            dropped.append(DroppedParameter(d.name, f"{d.reason}; {self.measurement.invariance_note}")
                           if note else d)
        self.base = BaseParameters(self.base.kept, self.base.scale, tuple(dropped),
                                   self.base.pivots)

    # -- subclasses ----------------------------------------------------------------------------
    @abstractmethod
    def _blocks(self) -> tuple[ParameterBlock, ...]:
        """The parameter blocks of this model, in column order."""

    # -- public ----------------------------------------------------------------------------------
    @property
    def uses_wrench(self) -> bool:
        """Whether the rows depend on the applied wrench (compliances are identified)."""
        return any(b.uses_wrench for b in self.blocks)

    @property
    def parameters(self) -> tuple[Parameter, ...]:
        """The identified (base) parameters as objects, in column order."""
        return tuple(self.full_parameters[i] for i in self._kept)

    @property
    def parameter_names(self) -> tuple[str, ...]:
        """Names of the identified (base) parameters, in column order."""
        return tuple(self.full_names[i] for i in self._kept)

    @property
    def dropped(self) -> tuple[DroppedParameter, ...]:
        """Parameters left out, with the reason."""
        return self.base.dropped

    @property
    def column_scale(self) -> np.ndarray:
        """Scale of each kept column: RMS over the identifiability pool of its unit group."""
        return self.base.scale

    @property
    def rows_per_experiment(self) -> int:
        return len(self.row_is_rotation)

    def kinematics(self, qs) -> ChainKinematics:
        qs = check_matrix(qs, self.robot.dof, "configurations")
        return chain_kinematics(self.robot, qs)

    def _wrenches(self, wrench_world, count: int) -> np.ndarray:
        if wrench_world is None:
            return np.zeros((count, 6))
        w = check_matrix(wrench_world, 6, "wrenches ([fx, fy, fz, mx, my, mz] each, N and N·m)")
        if w.shape[0] == 1 and count > 1:
            w = np.repeat(w, count, axis=0)
        if w.shape[0] != count:
            raise InvalidInput(f"got {w.shape[0]} wrenches for {count} configurations")
        return w

    def deviation(self, kin: ChainKinematics, wrench_world: np.ndarray, points=None,
                  rows: int = 6) -> np.ndarray:
        """World-aligned deviation ``[dp; dtheta]`` (m; rad) of tool points per unit error of each
        block parameter (the measurement's own parameters excluded), shape (N, k, rows, p_blocks).

        ``points``: indices of the tool points (default all); ``rows``: 6, or 3 for the position
        deviation only.
        """
        points = range(len(self.robot.tool_points)) if points is None else points
        p = sum(len(b.parameters) for b in self.blocks)
        out = np.zeros((len(kin.q), len(points), rows, p))
        start = 0
        for b in self.blocks:
            stop = start + len(b.parameters)
            b.deviation(kin, wrench_world, points, out[..., start:stop])
            start = stop
        return out

    def _deviation_rows(self) -> int:
        return 6 if self.measurement.senses_orientation else 3

    def _full_rows(self, kin: ChainKinematics, wrench_world: np.ndarray) -> np.ndarray:
        """Measurement rows for all full parameters, shape (N, rows, p_full)."""
        dev = self.deviation(kin, wrench_world, rows=self._deviation_rows())
        return self.measurement.rows(kin.point_position_world, dev)

    def _full_test_rows(self, kin: ChainKinematics, wrench_world: np.ndarray) -> np.ndarray:
        """Working-point position rows for all full parameters, shape (N, 3, p_full)."""
        dev = self.deviation(kin, wrench_world, points=(0,), rows=3)[:, 0]
        own = len(self.measurement.parameter_names)
        if own:
            dev = np.concatenate([dev, np.zeros(dev.shape[:2] + (own,))], axis=2)
        return dev

    def rows(self, qs, wrench_world=None, kin: ChainKinematics | None = None) -> np.ndarray:
        """B of each experiment, shape (N, rows, p): configurations (N, n), wrenches (N, 6)."""
        kin = kin or self.kinematics(qs)
        w = self._wrenches(wrench_world, len(kin.q))
        return self._full_rows(kin, w)[:, :, self._kept]

    def test_rows(self, qs, wrench_world=None, kin: ChainKinematics | None = None) -> np.ndarray:
        """B0 of each test pose, shape (N, 3, p): position rows of the working point."""
        kin = kin or self.kinematics(qs)
        w = self._wrenches(wrench_world, len(kin.q))
        return self._full_test_rows(kin, w)[:, :, self._kept]

    def row_sigma(self, sigma: float, sigma_rot: float | None) -> np.ndarray:
        """Noise standard deviation of each measurement row (m, or rad for orientation rows)."""
        return self.measurement.row_sigma(len(self.robot.tool_points), sigma, sigma_rot)

    def full_values(self, values) -> np.ndarray:
        """The full parameter vector of identified ``values`` (dropped parameters are zero)."""
        values = check_vector(values, len(self._kept),
                              f"values (one per identified parameter: {len(self._kept)})")
        full = np.zeros(len(self.full_names))
        full[self._kept] = values
        return full

    def apply(self, values=None, *, full_values=None):
        """The robot and measurement carrying parameter ``values`` (physical units).

        Args:
            values: one value per identified parameter (:attr:`parameters` order); dropped
                parameters are zero.
            full_values: instead, one value per full parameter (:attr:`full_names` order).

        Returns:
            an :class:`~robocal.models.applied.AppliedModel`.
        """
        from .applied import apply_values

        if (values is None) == (full_values is None):
            raise InvalidInput("give either values (identified parameters) or full_values")
        if full_values is None:
            full = self.full_values(values)
        else:
            full = check_vector(full_values, len(self.full_names),
                                f"full_values (one per parameter of {len(self.full_names)})")
        return apply_values(self, full)

    def describe(self) -> str:
        """One paragraph for people: model, parameter counts and what was dropped."""
        lines = [f"{self.kind} model, {self.measurement.name} measurement: "
                 f"{len(self.parameter_names)} identifiable of {len(self.full_names)} parameters"]
        for d in self.dropped:
            lines.append(f"  dropped {d.name}: {d.reason}")
        return "\n".join(lines)
