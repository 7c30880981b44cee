"""Manufacturing errors as centre displacements projected on the assembly's lines of action
(network.CentreError) against the closed forms of gearjax.manufacturing_errors (Peng & Wu, AGMA 14FTM20,
eqs 3–7), a carrier eccentricity against moving every pin, and user-named mesh groups."""

import dataclasses
import math
import warnings

import jax.numpy as jnp
import numpy as np
import pytest

from gearjax import analysis, manufacturing_errors as errors, network as nw, static
from gearjax.builders import Member, planetary_stage_network
from gearjax.dynamics import transmission_error

ALPHA = math.radians(20.0)


def _stage(**kw):
    m = 2e-3
    zs, zp, zr = 20, 31, 82
    rb = lambda z: 0.5 * m * z * math.cos(ALPHA)  # noqa: E731
    mem = dict(
        sun=Member(mass=0.4, inertia=2e-4, base_radius=rb(zs), bearing_stiffness=1e8, teeth=zs),
        ring=Member(mass=2.0, inertia=3e-2, base_radius=rb(zr), bearing_stiffness=1e8, torsional_stiffness=1e9, teeth=zr),
        carrier=Member(mass=3.0, inertia=2e-2, base_radius=0.5 * m * (zs + zp), bearing_stiffness=1e8),
        planet=Member(mass=0.3, inertia=1e-4, base_radius=rb(zp), bearing_stiffness=1e8, teeth=zp),
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return planetary_stage_network(**mem, n_planets=3, sun_mesh_stiffness=5e8, ring_mesh_stiffness=5e8,
                                       pressure_angle_sun=ALPHA, pressure_angle_ring=ALPHA, input_speed=100.0, input_torque=50.0, **kw)


def test_centre_errors_equal_closed_forms():
    sn = _stage()
    net = sn.network
    names = {b.kind: b.name for b in net.bodies if b.kind != "planet"}
    planets = [b for b in net.bodies if b.kind == "planet"]
    psi = np.array([float(p.angle) for p in planets])
    pins = np.array([[20e-6, 5e-6], [0, 0], [-7e-6, 3e-6]])  # (tangential, radial)
    errs = [nw.CentreError(p.name, x=pins[n, 1], y=pins[n, 0], frame="carrier") for n, p in enumerate(planets)]
    errs += [nw.CentreError(names["sun"], x=8e-6 * math.cos(0.3), y=8e-6 * math.sin(0.3), frame="body"),
             nw.CentreError(names["ring"], x=4e-6 * math.cos(1.1), y=4e-6 * math.sin(1.1), frame="ground")]
    model = nw.assemble(dataclasses.replace(net, errors=tuple(errs)))
    wc = float(sn.speeds["carrier"])
    ref = errors.stage_transmission_errors(psi, ALPHA, ALPHA, carrier_speed=wc, sun_speed=float(sn.speeds["sun"]),
                                           ring_speed=0.0, planet_speed=float(sn.speeds["planet"]), pin_errors=pins,
                                           sun_eccentricity=(8e-6, 0.3), ring_position_error=(4e-6, 1.1))
    t = jnp.linspace(0.0, 0.2, 41)
    e, _ = transmission_error(model, t)
    arg = 2 * np.pi * np.asarray(ref.freq)[None] * np.asarray(t)[:, None, None] + np.asarray(ref.phase)[None]
    e_ref = np.asarray(ref.e0)[None] + np.sum(np.asarray(ref.amp)[None] * np.sin(arg), axis=-1)
    np.testing.assert_allclose(np.asarray(e), e_ref, atol=1e-12 * np.max(np.abs(e_ref)))


def test_carrier_eccentricity_moves_every_pin():
    sn = _stage()
    net = sn.network
    planets = [b for b in net.bodies if b.kind == "planet"]
    cname = [b.name for b in net.bodies if b.kind == "carrier"][0]
    d = np.array([6e-6, -4e-6])  # carrier centre offset, turning with the carrier: fixed in its frame
    m_c = nw.assemble(dataclasses.replace(net, errors=(nw.CentreError(cname, x=d[0], y=d[1], frame="body"),)))
    pins = []
    for p in planets:
        er, et = np.array([math.cos(p.angle), math.sin(p.angle)]), np.array([-math.sin(p.angle), math.cos(p.angle)])
        pins.append(nw.CentreError(p.name, x=float(d @ er), y=float(d @ et), frame="carrier"))
    m_p = nw.assemble(dataclasses.replace(net, errors=tuple(pins)))
    np.testing.assert_allclose(np.asarray(m_c.te_const), np.asarray(m_p.te_const), atol=1e-20)
    assert float(np.max(np.abs(np.asarray(m_c.te_const)))) > 1e-6


def test_named_mesh_groups_and_load_sharing_by_group():
    sn = _stage()
    net = sn.network
    sun = [b.name for b in net.bodies if b.kind == "sun"][0]
    meshes = tuple(dataclasses.replace(m, group="suns" if m.a == sun else "rings") for m in net.meshes)
    model = nw.assemble(dataclasses.replace(net, meshes=meshes))
    groups = analysis.named_mesh_groups(model)
    assert set(groups) == {"suns", "rings"} and all(len(v) == 3 for v in groups.values())
    res = static.static_equilibrium(model, n_points=4)
    ls = analysis.load_sharing(model, res.mesh_force, group="suns")
    assert float(ls.max) == pytest.approx(1.0, abs=1e-8)
    with pytest.raises(ValueError, match="Unknown mesh group"):
        analysis.load_sharing(model, res.mesh_force, group="planets")
    with pytest.raises(ValueError, match="group"):
        nw.assemble(dataclasses.replace(net, meshes=(dataclasses.replace(net.meshes[0], group=""),) + net.meshes[1:]))
