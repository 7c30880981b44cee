"""Rotating-frame terms: a free rigid-body rotation stays neutral with gyroscopic/centripetal terms on."""

import warnings

import numpy as np

from gearjax import builders, solve


def _stage(gyro):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return builders.planetary_stage_from_geometry(
            z_sun=24, z_planet=24, z_ring=72, module=3e-3, face_width=0.03, n_planets=4,
            carrier_speed=75.0, gyroscopic=gyro, damping_ratio=0.02,
        )


def _state_eigenvalues(model):
    """Eigenvalues of the linearised first-order system (mean mesh stiffness) and its 2-norm."""
    M, C, K = (np.asarray(a) for a in (model.mass, model.damping + model.gyroscopic,
                                       model.stiffness - model.centripetal + model.mean_mesh_stiffness_matrix()))
    C = C + np.asarray(model.mesh_rows).T @ (np.asarray(model.mesh_damping)[:, None] * np.asarray(model.mesh_rows))
    n = M.shape[0]
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])
    ev = np.linalg.eigvals(A)
    return ev[np.argsort(np.abs(ev))], np.linalg.norm(A, 2)


def test_rigid_rotation_is_neutral_with_rotating_frame_terms():
    on, _ = _stage(True)
    off, _ = _stage(False)
    assert np.max(np.abs(np.asarray(on.centripetal))) > 0
    for model in (on, off):
        ev, norm = _state_eigenvalues(model)
        # the free rigid rotation is a double (defective) zero root: round-off ε splits it by
        # ~sqrt(ε‖A‖) (1.2e-3 1/s here), in either direction. Without the bearing-preload geometric
        # stiffness this pair was +41.5 1/s (divergence of the rigid mode).
        assert np.max(np.abs(ev[:2])) < 4.0 * np.sqrt(np.finfo(float).eps * norm)
        assert np.max(ev[2:].real) < -1.0  # every elastic mode damped (ζ = 0.02: about -67 1/s)


def test_rotating_frame_run_stays_bounded():
    model, info = _stage(True)
    res = solve.simulate(model, n_periods=4, n_transient=40, y0="zero", period=1.0 / info.mesh_frequency,
                         method="fixed")
    assert np.all(np.isfinite(np.asarray(res.mesh_force)))
    assert float(np.max(np.abs(np.asarray(res.mesh_force)))) < 1e4  # no load applied: vibration only
