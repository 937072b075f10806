"""One run (wmds_service/simulation.py): the loop's inputs, the chunked loop and its
callbacks, the frozen record, the parameter hash and the perceived acceleration."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from plant.layout import X, Y
from plant.params import PlantParams, apply_overrides, load_plant_params
from wmds_service.control.layout import C, D
from wmds_service.control.params import (
    SETUPS,
    ControlParams,
    build_control_vector,
    load_control_params,
)
from wmds_service.reference import ReferenceMotion
from wmds_service.scenarios.paper import build_paper_reference, build_reference
from wmds_service.simulation import SimulationResult, build_loop, params_hash, simulate

G = 9.80665  # m/s^2, standard gravity (CGPM 1901)
RECORDS = ("states", "outputs", "inputs", "diagnostics")


def _arc(v_m_s: float, kappa_1_m: float, duration_s: float, dt_s: float = 0.001
         ) -> ReferenceMotion:
    return build_reference(
        name="arc", description="constant speed and curvature", dt_s=dt_s,
        duration_s=duration_s, v0_m_s=v_m_s, accel_knots=[],
        curvature=lambda s: (np.full_like(s, kappa_1_m), np.zeros_like(s)))


@pytest.fixture(scope="module")
def plant() -> PlantParams:
    return load_plant_params()


@pytest.fixture(scope="module")
def cueing() -> ControlParams:
    return load_control_params(overrides={"tilt.enabled": 1, "washout.enabled": 1})


@pytest.fixture(scope="module")
def h8() -> ReferenceMotion:
    """2 s of the paper's horizontal-8 (12.2 m/s, into the first 25 m circle)."""
    return build_paper_reference("horizontal8", 0.001).truncated(2.0)


# --------------------------------------------------------------------------- build_loop
@pytest.mark.parametrize(("washout", "start_moving", "moving"), [
    (0, None, True), (1, None, False), (0, False, False), (1, True, True),
    (0, True, True), (1, False, False)])
def test_build_loop_full_scale_follows_start_moving(
        plant: PlantParams, washout: int, start_moving: bool | None, moving: bool) -> None:
    """Start moving (default: washout off) -> x0 at the reference's speed and yaw rate and
    the control vector's full-scale switch on; else at rest with the switch off."""
    control = load_control_params(overrides={"washout.enabled": washout})
    ref = _arc(8.0, 1.0 / 40.0, 0.1)  # 8 m/s, yaw rate 0.2 rad/s
    setup = SETUPS["dynCLC"]
    loop = build_loop(ref, setup, plant, control, start_moving=start_moving)
    assert loop.control_vector[C.FULL_SCALE] == (1.0 if moving else 0.0)
    if moving:
        assert loop.x0[X.VEL_X] == 8.0
        assert loop.x0[X.YAW_RATE] == pytest.approx(0.2, rel=1e-12)
        assert np.all(loop.x0[X.OMEGA:X.OMEGA + 3] > 0.0), "wheels rolling"
    else:
        assert loop.x0[X.VEL_X] == 0.0 and loop.x0[X.YAW_RATE] == 0.0
        assert np.all(loop.x0[X.OMEGA:X.OMEGA + 3] == 0.0)
    assert loop.x0[X.VEL_Y] == 0.0
    # one builder: the vector is build_control_vector's, nothing patched afterwards
    np.testing.assert_array_equal(
        loop.control_vector, build_control_vector(control, plant, setup, full_scale=moving))
    other = build_control_vector(control, plant, setup, full_scale=not moving)
    differs = np.flatnonzero(loop.control_vector != other)
    assert differs.tolist() == [C.FULL_SCALE]
    # simulate starts from the same state
    r = simulate(ref, setup, plant, control, start_moving=start_moving,
                 record_dtype=np.float64)
    np.testing.assert_array_equal(r.states[0], loop.x0)


# --------------------------------------------------------------------------- input checks
def test_simulate_rejects_a_reference_with_another_step(plant: PlantParams,
                                                        cueing: ControlParams) -> None:
    ref = _arc(5.0, 0.0, 0.2, dt_s=0.002)
    with pytest.raises(ValueError, match=r"reference dt 0\.002 s.*solver\.dt_s 0\.001 s"):
        simulate(ref, SETUPS["dynCLC"], plant, cueing)
    coarse = apply_overrides(plant, {"solver.dt_s": 0.002})
    r = simulate(ref, SETUPS["dynCLC"], coarse, cueing)  # the same step: accepted
    assert r.n_steps == 100


def test_simulate_rejects_another_record_type(plant: PlantParams, cueing: ControlParams,
                                              h8: ReferenceMotion) -> None:
    with pytest.raises(ValueError, match="numpy.float32 or numpy.float64"):
        simulate(h8.truncated(0.01), SETUPS["dynCLC"], plant, cueing, record_dtype=np.int32)  # type: ignore[arg-type]


# --------------------------------------------------------------------------- the record
def test_record_shapes_and_read_only(plant: PlantParams, cueing: ControlParams,
                                     h8: ReferenceMotion) -> None:
    r = simulate(h8, SETUPS["dynCLC"], plant, cueing)
    n = h8.n_samples - 1
    assert r.n_steps == n == 2000
    assert r.states.shape == (n + 1, X.N)
    assert r.outputs.shape == (n, Y.N)
    assert r.diagnostics.shape == (n, D.N)
    np.testing.assert_array_equal(r.t_s, h8.t_s[:n])
    for name in (*RECORDS, "t_s"):
        arr = getattr(r, name)
        assert not arr.flags.writeable, name
        idx = (0, 0) if arr.ndim == 2 else 0
        with pytest.raises(ValueError, match="read-only"):
            arr[idx] = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.params_hash = "x"  # type: ignore[misc]


def _noisy_observer() -> tuple[PlantParams, ControlParams]:
    """Noisy, biased sensors and the Kalman filter: the run depends on the noise samples of
    every step (a chunk that re-indexed them would change it)."""
    pl = load_plant_params(overrides={"sensors.imu_accel_noise_std_m_s2": 0.05,
                                      "sensors.imu_gyro_bias_rad_s": 0.001,
                                      "sensors.encoder_noise_std_rad_s": 0.1})
    ctl = load_control_params(overrides={"tilt.enabled": 1, "washout.enabled": 1,
                                         "mc.state_source": 2})
    return pl, ctl


@pytest.mark.parametrize("chunk", [1, 137, 500, 1999, 5000])
def test_chunked_run_equals_unchunked_bit_for_bit(h8: ReferenceMotion, chunk: int) -> None:
    pl, ctl = _noisy_observer()
    ref = h8.truncated(1.999)  # n = 1999: no chunk size but 1 divides it
    whole = simulate(ref, SETUPS["dynCLC"], pl, ctl, record_dtype=np.float64)
    calls: list[tuple[int, int]] = []
    rows: dict[str, list[np.ndarray]] = {name: [] for name in RECORDS}
    seen: list[SimulationResult] = []

    def on_chunk(res: SimulationResult, k0: int, k1: int) -> None:
        calls.append((k0, k1))
        seen.append(res)
        for name in RECORDS:  # what a live consumer reads at this moment
            a = getattr(res, name)
            rows[name].append(np.array(a[k0 + 1:k1 + 1] if name == "states" else a[k0:k1]))

    part = simulate(ref, SETUPS["dynCLC"], pl, ctl, on_chunk=on_chunk, chunk_steps=chunk,
                    record_dtype=np.float64)
    n = part.n_steps
    assert n == 1999
    # contiguous cover of 0..n in chunks of chunk_steps (the last one shorter)
    expected = [(k, min(n, k + chunk)) for k in range(0, n, chunk)]
    assert calls == expected
    assert all(res is part for res in seen), "the callback sees the result being filled"
    for name in RECORDS:
        a, b = getattr(whole, name), getattr(part, name)
        assert a.tobytes() == b.tobytes(), f"{name} differs between chunked and whole"
        live = np.concatenate(rows[name])
        final = b[1:] if name == "states" else b
        assert live.tobytes() == final.tobytes(), f"{name}: rows changed after their chunk"
    assert np.abs(whole.diagnostics[:, D.TILT_Y]).max() > 0.0
    assert np.isfinite(whole.states).all()


@pytest.mark.parametrize("chunk", [0, -3])
def test_non_positive_chunk_runs_step_by_step(plant: PlantParams, cueing: ControlParams,
                                              h8: ReferenceMotion, chunk: int) -> None:
    ref = h8.truncated(0.005)
    calls: list[tuple[int, int]] = []
    simulate(ref, SETUPS["dynCLC"], plant, cueing,
             on_chunk=lambda _r, k0, k1: calls.append((k0, k1)), chunk_steps=chunk)
    assert calls == [(k, k + 1) for k in range(5)]


def test_float32_record_is_the_float64_record_rounded(h8: ReferenceMotion) -> None:
    """The record's type does not change the run: on an open-loop kinematic setup with the
    observer on noisy sensors, each float32 value is the float64 one rounded."""
    pl, ctl = _noisy_observer()
    r64 = simulate(h8, SETUPS["kinOLC"], pl, ctl, record_dtype=np.float64)
    r32 = simulate(h8, SETUPS["kinOLC"], pl, ctl)
    for name in RECORDS:
        a32, a64 = getattr(r32, name), getattr(r64, name)
        assert a32.dtype == np.float32 and a64.dtype == np.float64, name
        np.testing.assert_array_equal(a32, a64.astype(np.float32), err_msg=name)
    # and the float64 record carries information the float32 one drops
    assert np.any(r64.states != r32.states.astype(np.float64))


# --------------------------------------------------------------------------- params_hash
def test_params_hash_changes_with_any_one_parameter(plant: PlantParams,
                                                    cueing: ControlParams) -> None:
    setup = SETUPS["dynCLC"]
    base = params_hash(plant, cueing, setup)
    assert len(base) == 64 and int(base, 16) >= 0  # sha256 hex
    # not otherwise: fresh loads, copies and overrides to the same value
    same_control = load_control_params(overrides={"tilt.enabled": 1, "washout.enabled": 1})
    assert params_hash(load_plant_params(), same_control, setup) == base
    assert params_hash(apply_overrides(plant, {"tire.friction_scale": 1.0}), cueing,
                       setup) == base
    assert params_hash(dataclasses.replace(plant), dataclasses.replace(cueing),
                       dataclasses.replace(setup)) == base
    # one parameter at a time: plant, control, setup, and a change of one ulp
    fs = plant.tire.friction_scale
    changed = [
        params_hash(apply_overrides(plant, {"tire.friction_scale": 0.9}), cueing, setup),
        params_hash(apply_overrides(plant, {"tire.friction_scale": float(np.nextafter(fs, 2))}),
                    cueing, setup),
        params_hash(apply_overrides(plant, {"sensors.seed": plant.sensors.seed + 1}), cueing,
                    setup),
        params_hash(plant, load_control_params(overrides={
            "tilt.enabled": 1, "washout.enabled": 1, "pi.kp_ax": cueing.pi.kp_ax + 0.01}),
            setup),
        params_hash(plant, load_control_params(overrides={"tilt.enabled": 1,
                                                          "washout.enabled": 0}), setup),
        params_hash(plant, cueing, SETUPS["dynOLC"]),
        params_hash(plant, cueing, SETUPS["kinCLC"]),
    ]
    assert base not in changed
    assert len(set(changed)) == len(changed)


def test_result_carries_its_params_hash(plant: PlantParams, cueing: ControlParams,
                                        h8: ReferenceMotion) -> None:
    r = simulate(h8.truncated(0.01), SETUPS["kinCLC"], plant, cueing)
    assert r.params_hash == params_hash(plant, cueing, SETUPS["kinCLC"])


# --------------------------------------------------------------------------- perceived
def test_perceived_is_platform_acceleration_plus_tilt_gravity(
        plant: PlantParams, h8: ReferenceMotion) -> None:
    """Paper eq. 9-11 'sim': a_x + g sin(tilt_x), a_y + g sin(tilt_y), yaw acc, from the
    float32 record taken in float64."""
    control = load_control_params(overrides={"tilt.enabled": 1, "washout.enabled": 0})
    r = simulate(h8, SETUPS["dynCLC"], plant, control)
    y = np.array(r.outputs, dtype=np.float64)
    d = np.array(r.diagnostics, dtype=np.float64)
    ax = y[:, Y.AX_TRUE] + G * np.sin(d[:, D.TILT_X])
    ay = y[:, Y.AY_TRUE] + G * np.sin(d[:, D.TILT_Y])
    yz = y[:, Y.YAW_ACC_TRUE]
    got = r.perceived()
    for name, mine, theirs in zip(("ax", "ay", "yaw_acc"), (ax, ay, yz), got, strict=True):
        assert theirs.dtype == np.float64 and theirs.shape == (r.n_steps,), name
        np.testing.assert_allclose(theirs, mine, rtol=0, atol=1e-12, err_msg=name)
    rows = slice(5, 1500, 7)
    for name, full, part in zip(("ax", "ay", "yaw_acc"), got, r.perceived(rows), strict=True):
        np.testing.assert_array_equal(part, full[rows], err_msg=name)
    # the tilt term is exercised: sustained ay in the curve tilts the cabin (roll)
    tilt_part = G * np.sin(d[:, D.TILT_Y])
    print(f"horizontal-8 2 s tilt on: max |g sin(tilt_y)| {np.abs(tilt_part).max():.3f} m/s^2")
    assert np.abs(tilt_part).max() > 0.1
