"""One trial of a virtual calibration: draw a true robot, measure the plan on it, identify, compare.

1. A true robot (:func:`~robocal.simulation.truth.draw_truth`) from the error sources, seeded by
   ``(seed, trial)``; the tracker's frame is the world.
2. The plan's experiments measured on it (:func:`robocal.identification.simulate_measurements`:
   deflection under the calibration wrench by fixed-point iteration, Gaussian noise ``sigma`` m,
   ``sigma_rot`` rad, from the generator ``(seed, trial, NOISE_STREAM)``).
3. :func:`robocal.identification.identify` (the code behind ``robocal identify``, iterated to
   convergence, no cross-validation): the identified robot and the tracker frame.
4. At every test pose, the error after calibration: the true working point under the test wrench
   minus where the identified robot says it is (in the tracker frame: the identified robot carried
   by the identified tracker frame). A model without compliances (geometric) predicts no
   deflection: compensating with it leaves the deflection under the machining wrench.
5. The error before calibration: the nominal robot, rigid at the test poses (what an
   uncalibrated controller commands: no deflection compensation), in the tracker frame found by
   the best rigid fit of the nominal model's predictions (nominal compliances under the
   calibration wrench) to the measured targets of the experiments: a base registration with the
   tracker, nothing identified. (Distance measurements give no points: the tracker is the world.)

With several tracker stations (``stations_xyz``, :mod:`.stations`) the truth carries the frames
of stations 2..k, every target is measured from the stations that see it (``visible``), the
identification fits every station's frame, and the errors are taken in the first station's frame
(the true one: world axes at its place; the identified one: ``ident.frames`` of station "1"),
the registration of step 5 on the first station's points. With one station whose line of sight
hides a target at some experiment (``visible`` (m, 1, t)), that target is left out of the table
there (its noise is drawn and not used: the other targets read what they read with it), as the
plan measures.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..errors import InvalidInput
from .truth import draw_truth

NOISE_STREAM = 0x6E6F6973
"""Third seed word of the measurement-noise generator (the sources use their names' CRC)."""


@dataclass(frozen=True, eq=False)
class TrialSetup:
    """Everything a trial needs (picklable: it travels to executor workers).

    Attributes:
        model: the plan's identification model (nominal robot). reference: the complete model the
            truth is drawn in. sources: the error sources.
        q, wrench_world: the experiments, (m, n) rad or m, (m, 6) N and N·m.
        test_q, test_wrench_world: the test poses, (s, n), (s, 6).
        sigma (m), sigma_rot (rad or None), repeats, seed: the measurement and the draws.
        stations_xyz: (k, 3) tracker station places, m, k >= 2, or None (one station, the world).
        visible: (m, k, t) bool, which station sees which target at each experiment; one
            station: (m, 1, t), the targets measured, or None: every target
            (:func:`~robocal.simulation.stations.trial_visibility`).
    """

    model: object
    reference: object
    sources: tuple
    q: np.ndarray
    wrench_world: np.ndarray
    test_q: np.ndarray
    test_wrench_world: np.ndarray
    sigma: float
    sigma_rot: float | None
    repeats: int
    seed: int
    stations_xyz: np.ndarray | None = None
    visible: np.ndarray | None = None

    @property
    def stations(self) -> int:
        """Tracker stations the truth is measured from."""
        return 1 if self.stations_xyz is None else len(self.stations_xyz)


@dataclass(frozen=True)
class TrialResult:
    """Position errors of the working point at the test poses, (s, 3), m (tracker = world axes):
    ``after`` calibration and ``before`` (nominal robot); ``noise_ratio`` of the fit."""

    trial: int
    after: np.ndarray
    before: np.ndarray
    noise_ratio: float


def working_points(robot, qs, wrench_world, deflection=None) -> np.ndarray:
    """World positions of ``robot``'s working point at ``qs`` (N, 3), m; ``deflection(q, w)``
    (rad or m) added to each configuration when given."""
    data = robot.model.createData()
    out = np.empty((len(qs), 3))
    for a, (q, w) in enumerate(zip(qs, wrench_world)):
        qd = q if deflection is None else q + deflection(q, w)
        pin.framesForwardKinematics(robot.model, data, robot.to_pinocchio(qd))
        oMt = data.oMf[robot.tool_frame_id]
        out[a] = oMt.rotation @ robot.tool_points[0] + oMt.translation
    return out


def _experiment_indices(table) -> np.ndarray:
    """Each line's experiment as an index into the plan's (a simulated table numbers them
    "1".. "m" in plan order)."""
    return np.array([int(x) - 1 for x in table.experiment], dtype=int)


def registration(setup: TrialSetup, table) -> pin.SE3:
    """``tracker_M_world`` of the nominal robot: the rigid fit of its predictions at the
    experiments (nominal compliances) to the measured targets; identity for distances."""
    from ..identification.frame_fit import fit_rigid_transform
    from .truth import nominal_full_values

    kind = setup.model.measurement.name
    if kind == "distance":
        return pin.SE3.Identity()
    nominal = setup.reference.apply(full_values=nominal_full_values(setup.reference))
    reading = nominal.measure(setup.q, setup.wrench_world)
    points = reading[..., :3, 3] if kind == "pose" else reading          # (m, k, 3)
    first = np.array([s == "1" for s in table.station], dtype=bool)  # the first station's
    e = _experiment_indices(table)[first]
    points = points[e, np.asarray(table.target)[first]]  # in table order
    measured = np.asarray(table.position_tracker)[first]
    fallback = (pin.SE3.Identity() if setup.stations_xyz is None
                else pin.SE3(np.eye(3), -np.asarray(setup.stations_xyz[0], dtype=float)))
    try:
        return fit_rigid_transform(points, measured)
    except InvalidInput:
        return fallback


def run_trial(setup: TrialSetup, trial: int) -> TrialResult:
    """One trial (see the module docstring)."""
    from ..identification import identify, simulate_measurements

    truth = draw_truth(setup.reference, setup.sources, setup.seed, trial, setup.stations)
    rng = np.random.default_rng([int(setup.seed), int(trial), NOISE_STREAM])
    first = 0
    if setup.stations_xyz is None:
        table = simulate_measurements(truth, setup.q, setup.wrench_world, setup.sigma, rng,
                                      sigma_rot=setup.sigma_rot, repeats=setup.repeats)
        if setup.visible is not None:  # the targets the tracker sees
            e = _experiment_indices(table)
            table = table.subset(np.asarray(setup.visible, dtype=bool)[e, 0, table.target])
    else:
        from .stations import station_measurements

        frames_true = truth.station_frames(setup.stations_xyz)
        table = station_measurements(truth, setup.q, setup.wrench_world, frames_true,
                                     setup.visible, setup.sigma, rng, setup.sigma_rot,
                                     setup.repeats)
    ident = identify(setup.model, table, setup.sigma, setup.sigma_rot, cross_validate=False)
    true_p = truth.working_point(setup.test_q, setup.test_wrench_world)
    if setup.stations_xyz is not None:  # in the first station's frame (world axes at c_1)
        true_p = true_p - frames_true[0].translation
        first = list(ident.stations).index("1")
    applied = ident.applied
    deflects = setup.model.uses_wrench and applied.robot.nominal_compliance is not None
    predicted_world = working_points(applied.robot, setup.test_q, setup.test_wrench_world,
                                     applied.deflection if deflects else None)
    frame = (ident.frames[first] if setup.model.measurement.name != "distance"
             else pin.SE3.Identity())
    predicted = (predicted_world - frame.translation) @ frame.rotation  # world -> tracker
    T = registration(setup, table)
    nominal_p = working_points(setup.model.robot, setup.test_q, setup.test_wrench_world)
    before = true_p - (nominal_p @ T.rotation.T + T.translation)
    return TrialResult(int(trial), true_p - predicted, before, float(ident.noise_ratio))


def run_trials(setup: TrialSetup, trials) -> list[TrialResult]:
    """Several trials, in order (one executor task)."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        return [run_trial(setup, t) for t in trials]


def run_trials_on_worker(setup: TrialSetup, trials) -> list[TrialResult]:
    """:func:`run_trials` on a Dask worker: BLAS on one thread for the whole worker first.

    Workers may be threads of one process (``LocalCluster(processes=False)``); the
    ``threadpool_limits`` context of :func:`run_trials` is process-wide, so two tasks leaving
    it at different times could let another run on a multi-threaded BLAS and round differently
    (as :func:`robocal.batch.plan_text_on_worker`).
    """
    from ..cli import _one_blas_thread

    _one_blas_thread()
    return run_trials(setup, trials)


__all__ = ["NOISE_STREAM", "TrialResult", "TrialSetup", "registration", "run_trial", "run_trials",
           "run_trials_on_worker", "working_points"]
