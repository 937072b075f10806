"""MF 5.2 tire: MFeval reference values, physical sanity, the WMDS tire file, vectorisation."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from plant.tire import (
    N_PARAMETERS,
    SCALING_NAMES,
    WMDS_TIRE_FILE,
    TireIndex,
    TireParameters,
    _layout,
    cornering_stiffness,
    mf52_cornering_stiffness,
    mf52_forces,
    read_tir,
    relaxation_lengths,
    rolling_resistance_moment,
    steady_state_forces,
    with_scaling,
)

DATA = Path(__file__).resolve().parents[1] / "data"
MF52_FILE = DATA / "MagicFormula52_Parameters.tir"
MF52_REFERENCE = DATA / "mf52_reference.csv"
GENERIC_FILE = DATA / "Generic_Pac02Tire.tir"

#: Worst deviation from MFeval over the 441 rows of mf52_reference.csv, relative to
#: max(|value|, 1 N or N m), measured (plain Python and numba alike) on 2026-12-17: 5.73e-15
#: (Mz; Fx 4.69e-15, Fy 4.56e-15). The bound asserted is twice that.
MF52_MEASURED_WORST = 5.73e-15
MF52_BOUND = 2.0 * MF52_MEASURED_WORST

#: paper Table 1
PAPER_CORNERING_STIFFNESS_N_RAD = 67_000.0


@pytest.fixture(scope="module")
def wmds() -> TireParameters:
    return read_tir(WMDS_TIRE_FILE)


def _read_reference(path: Path) -> tuple[list[str], list[str], np.ndarray]:
    header = [line for line in path.read_text().splitlines() if line.startswith("#")]
    lines = [line for line in path.read_text().splitlines() if line and not line.startswith("#")]
    names = lines[0].split(",")
    data = np.array([[float(v) for v in line.split(",")] for line in lines[1:]])
    return header, names, data


# --------------------------------------------------------------------------- MFeval reference
def test_matches_mfeval_reference_on_every_row() -> None:
    header, names, data = _read_reference(MF52_REFERENCE)
    assert any("useMode = 111" in line for line in header), "reference is not useMode 111"
    assert names == ["Fz", "kappa", "alpha", "gamma", "Vx", "Fx", "Fy", "Mz"]
    tire = read_tir(MF52_FILE)
    fz, kappa, alpha, gamma, vx = (data[:, i] for i in range(5))
    outputs = steady_state_forces(tire, fz, kappa, alpha, gamma, vx)

    worst = (0.0, 0.0, "", -1)
    for name, mine, ref in zip(("Fx", "Fy", "Mz"), outputs, data[:, 5:].T, strict=True):
        deviation = np.abs(mine - ref)
        relative = deviation / np.maximum(np.abs(ref), 1.0)
        row = int(np.argmax(relative))
        if relative[row] >= worst[0]:
            worst = (float(relative[row]), float(deviation[row]), name, row)
    rel, dev, name, row = worst
    summary = (
        f"worst deviation from MFeval over {len(data)} rows: {name} rel {rel:.3e} "
        f"(abs {dev:.3e}) at Fz, kappa, alpha, gamma, Vx = {data[row, :5].tolist()}"
    )
    print(summary)
    assert rel <= MF52_BOUND, summary


def test_mfeval_reference_covers_combined_slip_and_camber() -> None:
    # guards against a reference file that would not exercise the combined/camber equations
    _, _, data = _read_reference(MF52_REFERENCE)
    assert np.any((data[:, 1] != 0) & (data[:, 2] != 0) & (data[:, 3] != 0))


# --------------------------------------------------------------------------- other PAC2002 file
@pytest.mark.parametrize("fz", [2_000.0, 10_000.0, 20_000.0, 35_000.0])
def test_generic_pac2002_file_gives_sane_forces(fz: float) -> None:
    tire = read_tir(GENERIC_FILE)
    assert tire.FNOMIN == 35_000.0 and tire.LFZO == pytest.approx(0.580904846)
    kappa, alpha = np.meshgrid(np.linspace(-1.0, 1.0, 81), np.linspace(-0.6, 0.6, 97))
    fx, fy, mz = steady_state_forces(tire, fz, kappa, alpha, 0.0, 15.0)
    assert np.all(np.isfinite(fx)) and np.all(np.isfinite(fy)) and np.all(np.isfinite(mz))

    # pure slip signs (ISO-W): positive alpha -> negative Fy, positive kappa -> positive Fx
    assert np.all(fy[(alpha > 0.02) & (kappa == 0)] < 0)
    assert np.all(fy[(alpha < -0.02) & (kappa == 0)] > 0)
    assert np.all(fx[(kappa > 0.005) & (alpha == 0)] > 0)
    assert np.all(fx[(kappa < -0.005) & (alpha == 0)] < 0)
    # and in combined slip
    assert np.all(fx[kappa > 0.01] > 0) and np.all(fx[kappa < -0.01] < 0)
    assert np.all(fy[alpha > 0.05] < 0) and np.all(fy[alpha < -0.05] > 0)

    # friction limit: mu from (4.E13), (4.E23) at this load; the shifts SVy, SVyk (ply steer,
    # kappa-induced side force) add a few per cent at the lightest load
    dfz = (fz - tire.nominal_load_n) / tire.nominal_load_n
    mu_x = (tire.PDX1 + tire.PDX2 * dfz) * tire.LMUX
    mu_y = (tire.PDY1 + tire.PDY2 * dfz) * tire.LMUY
    assert np.abs(fx).max() <= 1.1 * mu_x * fz
    assert np.abs(fy).max() <= 1.1 * mu_y * fz
    assert np.hypot(fx, fy).max() <= 1.1 * max(mu_x, mu_y) * fz


# --------------------------------------------------------------------------- WMDS tire file
def test_wmds_file_is_paper_table_1(wmds: TireParameters) -> None:
    assert WMDS_TIRE_FILE.is_file()
    assert WMDS_TIRE_FILE.parent == Path(__file__).resolve().parents[2] / "plant" / "tire" / "data"
    assert wmds.FITTYP == 6
    assert wmds.fnomin_n == 4000.0
    assert wmds.unloaded_radius_m == 0.15
    assert wmds.vertical_stiffness_n_m == 200_000.0
    assert wmds.vertical_damping_n_s_m == 50.0
    lateral_195_65r15 = {
        "PCY1": 1.3223, "PDY1": 1.0141, "PDY2": -0.12274, "PDY3": -1.0426, "PEY1": -0.63772,
        "PEY2": -0.050782, "PEY3": -0.27333, "PEY4": -8.3143, "PKY1": -19.797, "PKY2": 1.7999,
        "PKY3": 0.0095418, "PHY1": 0.0011453, "PHY2": -6.6688e-5, "PHY3": 0.044112,
        "PVY1": 0.031305, "PVY2": -0.0085749, "PVY3": -0.092912, "PVY4": -0.27907,
    }  # fmt: skip
    for key, value in lateral_195_65r15.items():
        assert getattr(wmds, key) == value, key
    assert all(getattr(wmds, name) == 1.0 for name in SCALING_NAMES)


def test_wmds_cornering_stiffness_is_67_kn_per_rad(wmds: TireParameters) -> None:
    fz = 4000.0
    # numerically: dFy/dalpha at alpha = 0, kappa = 0, gamma = 0 (central difference)
    h = 1e-5
    fy_plus = steady_state_forces(wmds, fz, 0.0, h, 0.0, 10.0)[1]
    fy_minus = steady_state_forces(wmds, fz, 0.0, -h, 0.0, 10.0)[1]
    numeric = -float(fy_plus - fy_minus) / (2.0 * h)
    # analytically: Kya = PKY1 Fz0 sin(2 atan(Fz / (PKY2 Fz0))) (4.E25) from the file's values
    analytic = -wmds.PKY1 * wmds.FNOMIN * math.sin(2.0 * math.atan(fz / (wmds.PKY2 * wmds.FNOMIN)))
    assert float(cornering_stiffness(wmds, fz)) == pytest.approx(analytic, rel=1e-12)
    assert mf52_cornering_stiffness(wmds.as_array(), fz) == pytest.approx(analytic, rel=1e-12)
    for value in (numeric, analytic):
        assert value == pytest.approx(PAPER_CORNERING_STIFFNESS_N_RAD, rel=0.02)
    # the slope at alpha = 0 differs from Kya only through the small ply-steer shift SHy
    assert numeric == pytest.approx(analytic, rel=2e-3)


@pytest.mark.parametrize("fz", [1000.0, 2000.0, 4000.0, 6000.0, 8000.0])
@pytest.mark.parametrize("vx", [0.0, 0.5, 5.0, 15.0])
def test_wmds_tire_is_sensible_for_the_simulator(
    wmds: TireParameters, fz: float, vx: float
) -> None:
    kappa = np.linspace(-1.0, 1.0, 401)
    alpha = np.linspace(-0.5, 0.5, 401)
    fx = steady_state_forces(wmds, fz, kappa, 0.0, 0.0, vx)[0]
    fy, mz = steady_state_forces(wmds, fz, 0.0, alpha, 0.0, vx)[1:]
    mu_x, mu_y = fx.max() / fz, -fy.min() / fz
    assert 0.9 <= mu_x <= 1.2 and 0.85 <= mu_y <= 1.1  # friction about 1 at 1..8 kN
    assert -fx.min() / fz == pytest.approx(mu_x, rel=0.02)  # braking ~ driving (no PEX4)
    assert 0.6 * mu_x <= -fx[0] / fz <= 0.8 * mu_x  # locked wheel keeps 60..80 % of the peak
    assert np.all(fx[kappa > 0] > 0) and np.all(fx[kappa < 0] < 0)
    assert np.all(fy[alpha > 0.005] < 0) and np.all(fy[alpha < -0.005] > 0)
    assert abs(fy[alpha == 0][0]) < 0.02 * fz  # ply steer / conicity only
    if vx > 0.0:
        # self-aligning at small slip angles: Mz has the sign of alpha, and is of the order of
        # trail (about 0.1 R0 .. 0.2 R0) times force
        small = (alpha > 0.01) & (alpha < 0.05)
        assert np.all(mz[small] > 0)
        assert mz.max() < 0.3 * wmds.unloaded_radius_m * mu_y * fz
    # combined slip stays near the friction circle
    k_grid, a_grid = np.meshgrid(np.linspace(-1.0, 1.0, 81), np.linspace(-0.6, 0.6, 61))
    cx, cy, cz = steady_state_forces(wmds, fz, k_grid, a_grid, 0.0, vx)
    assert np.hypot(cx, cy).max() <= 1.1 * max(mu_x, mu_y) * fz
    assert np.all(cx[k_grid > 0.01] > 0) and np.all(cy[a_grid > 0.01] < 0)
    assert np.all(np.isfinite(cz))


def test_wmds_relaxation_lengths(wmds: TireParameters) -> None:
    p = wmds.as_array()
    sigma_kappa, sigma_alpha = relaxation_lengths(p, 4000.0)
    # MF 5.2: sigma_kappa = Fz (PTX1 + PTX2 dfz) exp(-PTX3 dfz) R0/Fz0 = PTX1 R0 at Fz = Fz0
    assert sigma_kappa == pytest.approx(wmds.PTX1 * 0.15, rel=1e-12)
    # designed as Kya / Cy with Cy = 200 kN/m (see the file)
    assert sigma_alpha == pytest.approx(float(cornering_stiffness(wmds, 4000.0)) / 200e3, rel=0.02)
    for fz in (1000.0, 4000.0, 8000.0):
        s_k, s_a = relaxation_lengths(p, fz)
        assert 0.03 < s_k < 0.5 and 0.05 < s_a < 0.6
    # saturated to FZMIN: stays positive for zero or negative load
    assert relaxation_lengths(p, 0.0) == relaxation_lengths(p, wmds.FZMIN)
    assert min(relaxation_lengths(p, -10.0)) > 0.0
    s_k, s_a = relaxation_lengths(with_scaling(wmds, LSGKP=2.0, LSGAL=0.5).as_array(), 4000.0)
    assert (s_k, s_a) == pytest.approx((2.0 * sigma_kappa, 0.5 * sigma_alpha), rel=1e-12)


def test_rolling_resistance_opposes_rolling_and_is_smooth(wmds: TireParameters) -> None:
    p = wmds.as_array()
    fz = 4000.0
    # My = -R0 Fz QSY1 for forward rolling, QSY2..4 = 0 in the WMDS file
    assert rolling_resistance_moment(p, fz, 0.0, 10.0) == pytest.approx(-0.15 * fz * 0.01)
    assert rolling_resistance_moment(p, fz, 0.0, -10.0) == pytest.approx(0.15 * fz * 0.01)
    assert rolling_resistance_moment(p, fz, 0.0, 0.0) == 0.0
    assert rolling_resistance_moment(p, 0.0, 0.0, 10.0) == 0.0
    speeds = np.linspace(-1.0, 1.0, 2001)
    my = np.array([rolling_resistance_moment(p, fz, 0.0, v) for v in speeds])
    assert np.all(np.diff(my) <= 0.0)  # monotonic: no chatter through standstill
    assert np.abs(np.diff(my)).max() < 0.02 * 6.0  # no jump
    np.testing.assert_allclose(my, -my[::-1], atol=1e-12)  # odd in vx
    # all four MF 5.2 terms (QSY2..4 set on a copy of the WMDS tire)
    tire = dataclasses.replace(wmds, QSY2=0.002, QSY3=0.003, QSY4=0.0004)
    expected = -0.15 * fz * (0.01 + 0.002 * 500.0 / 4000.0 + 0.003 * 0.5 + 0.0004 * 0.5**4)
    value = rolling_resistance_moment(tire.as_array(), fz, 500.0, 0.5 * tire.LONGVL)
    assert value == pytest.approx(expected * math.tanh(0.5 * tire.LONGVL / 0.1), rel=1e-12)


# --------------------------------------------------------------------------- API behaviour
def test_with_scaling_lky_scales_cornering_stiffness(wmds: TireParameters) -> None:
    soft = with_scaling(wmds, LKY=0.6)
    assert soft.LKY == 0.6 and wmds.LKY == 1.0  # new object, original untouched
    fz = np.array([1000.0, 4000.0, 8000.0])
    np.testing.assert_allclose(cornering_stiffness(soft, fz), 0.6 * cornering_stiffness(wmds, fz))
    h = 1e-6
    slope = -(steady_state_forces(soft, fz, 0.0, h, 0.0, 10.0)[1]
              - steady_state_forces(soft, fz, 0.0, -h, 0.0, 10.0)[1]) / (2 * h)  # fmt: skip
    np.testing.assert_allclose(slope, 0.6 * cornering_stiffness(wmds, fz), rtol=5e-3)
    # factors multiply the file's value
    assert with_scaling(soft, LKY=0.5).LKY == pytest.approx(0.3)
    assert with_scaling(wmds, LMUX=0.5, LMUY=0.5).LMUX == 0.5
    with pytest.raises(ValueError, match="PKY1"):
        with_scaling(wmds, PKY1=2.0)
    with pytest.raises(ValueError, match="not finite"):
        with_scaling(wmds, LKY=math.nan)


def test_friction_scaling_scales_peak_forces(wmds: TireParameters) -> None:
    slippery = with_scaling(wmds, LMUX=0.5, LMUY=0.5)
    kappa = np.linspace(0.0, 1.0, 1001)
    peak = steady_state_forces(wmds, 4000.0, kappa, 0.0, 0.0, 10.0)[0].max()
    peak_half = steady_state_forces(slippery, 4000.0, kappa, 0.0, 0.0, 10.0)[0].max()
    assert peak_half == pytest.approx(0.5 * peak, rel=1e-6)


def test_broadcast_equals_one_by_one(wmds: TireParameters) -> None:
    fz = np.array([[1500.0], [4000.0], [7000.0]])  # (3, 1)
    kappa = np.array([-0.2, -0.01, 0.0, 0.05, 0.3])  # (5,)
    alpha = np.array([[[-0.1]], [[0.04]]])  # (2, 1, 1)
    gamma, vx = 0.02, 8.0
    fx, fy, mz = steady_state_forces(wmds, fz, kappa, alpha, gamma, vx)
    assert fx.shape == fy.shape == mz.shape == (2, 3, 5)
    p = wmds.as_array()
    for index in np.ndindex(2, 3, 5):
        point = (float(fz[index[1], 0]), float(kappa[index[2]]), float(alpha[index[0], 0, 0]))
        one = mf52_forces(p, *point, gamma, vx)
        assert (fx[index], fy[index], mz[index]) == one


def test_scalar_inputs_give_0d_arrays(wmds: TireParameters) -> None:
    fx, fy, mz = steady_state_forces(wmds, 4000.0, 0.05, 0.02, 0.0, 10.0)
    assert fx.shape == fy.shape == mz.shape == ()
    assert (float(fx), float(fy), float(mz)) == mf52_forces(
        wmds.as_array(), 4000.0, 0.05, 0.02, 0.0, 10.0
    )
    assert cornering_stiffness(wmds, 4000.0).shape == ()


def test_limits_saturate_inputs(wmds: TireParameters) -> None:
    p = wmds.as_array()
    # loads, slips and camber beyond the file's ranges act as the range limit
    assert mf52_forces(p, 50_000.0, 0.1, 0.05, 0.0, 10.0) == mf52_forces(
        p, wmds.FZMAX, 0.1, 0.05, 0.0, 10.0
    )
    assert mf52_forces(p, 4000.0, 3.0, 0.05, 0.0, 10.0) == mf52_forces(
        p, 4000.0, wmds.KPUMAX, 0.05, 0.0, 10.0
    )
    assert mf52_forces(p, 4000.0, 0.1, -2.0, 0.0, 10.0) == mf52_forces(
        p, 4000.0, 0.1, wmds.ALPMIN, 0.0, 10.0
    )
    assert mf52_forces(p, 4000.0, 0.1, 0.05, 0.5, 10.0) == mf52_forces(
        p, 4000.0, 0.1, 0.05, wmds.CAMMAX, 10.0
    )
    assert mf52_forces(p, 20.0, 0.1, 0.05, 0.0, 10.0) == mf52_forces(
        p, wmds.FZMIN, 0.1, 0.05, 0.0, 10.0
    )
    # no contact, no force
    assert mf52_forces(p, 0.0, 0.1, 0.05, 0.0, 10.0) == (0.0, 0.0, 0.0)
    assert mf52_forces(p, -100.0, 0.1, 0.05, 0.0, 10.0) == (0.0, 0.0, 0.0)


def test_curvature_factors_are_clamped_to_one(wmds: TireParameters) -> None:
    # Ey = PEY1 (1 - PEY3 sign(alpha_y)) > 1 would make Fy0 non-monotonic beyond the peak and
    # change sign; the clamp (limit checks on) keeps it a proper Magic Formula curve
    tire = dataclasses.replace(wmds, PEY1=3.0, PEY3=0.0, PHY1=0.0, PVY1=0.0, PHY2=0.0, PVY2=0.0)
    clamped = dataclasses.replace(tire, PEY1=1.0)
    alpha = np.linspace(-0.5, 0.5, 101)
    np.testing.assert_array_equal(
        steady_state_forces(tire, 4000.0, 0.0, alpha, 0.0, 10.0)[1],
        steady_state_forces(clamped, 4000.0, 0.0, alpha, 0.0, 10.0)[1],
    )


def test_low_speed_reduction_follows_vxlow(wmds: TireParameters) -> None:
    # the WMDS file switches the reduction off: forces act on the given slips at standstill
    p = wmds.as_array()
    assert wmds.VXLOW == 0.0
    fx, fy, mz = mf52_forces(p, 4000.0, 0.05, 0.03, 0.0, 0.0)
    assert (fx, fy) == mf52_forces(p, 4000.0, 0.05, 0.03, 0.0, 10.0)[:2]
    assert fx > 0.5 * 4000.0 and fy < -0.3 * 4000.0
    # at standstill the pneumatic trail (cos alpha' = vx / Vc) vanishes: only s Fx is left
    assert mz == pytest.approx(wmds.UNLOADED_RADIUS * wmds.SSZ2 * fy / wmds.FNOMIN * fx)
    # with VXLOW = 1 m/s (MFeval): alpha fades to 0 at standstill, shifts fade smoothly
    p_low = dataclasses.replace(wmds, VXLOW=1.0).as_array()
    assert mf52_forces(p_low, 4000.0, 0.0, 0.03, 0.0, 0.0)[1] == 0.0
    assert mf52_forces(p_low, 4000.0, 0.0, 0.03, 0.0, 2.0) == mf52_forces(
        p, 4000.0, 0.0, 0.03, 0.0, 2.0
    )
    speeds = np.linspace(0.0, 2.0, 401)
    fy_low = np.array([mf52_forces(p_low, 4000.0, 0.0, 0.03, 0.0, v)[1] for v in speeds])
    # |Fy| grows with the restored slip angle while vx (1 + tan alpha) < VXLOW, then only the
    # (ply steer) shifts still fade in; no jump anywhere
    assert np.all(np.diff(fy_low[speeds < 0.9]) < 0.0)
    assert np.abs(np.diff(fy_low)).max() < 0.05 * 4000.0


def test_parameter_vector_layout(wmds: TireParameters) -> None:
    p = wmds.as_array()
    assert p.dtype == np.float64 and p.shape == (N_PARAMETERS,) == (len(TireIndex),)
    field_of = {"ALPHA_STAR": "alpha_star"}
    for name, index in TireIndex.__members__.items():
        assert getattr(_layout, name) == int(index)  # plain int constants match the enum
        assert type(getattr(_layout, name)) is int
        assert p[index] == getattr(wmds, field_of.get(name, name))
    other = {"source", "extras"}
    coefficient_fields = {f.name for f in dataclasses.fields(TireParameters)} - other
    assert coefficient_fields == {field_of.get(name, name) for name in TireIndex.__members__}
    # MF 5.2 keeps its indices 0..144; MF 6.x terms and the version field come after them
    assert sorted(int(i) for i in TireIndex) == list(range(N_PARAMETERS))
    assert _layout.N_MF52_PARAMETERS == 145 == TireIndex.MBELT + 1 == TireIndex.FITTYP
    assert p[TireIndex.FITTYP] == 6.0


def test_parameters_are_immutable_and_validated(wmds: TireParameters) -> None:
    with pytest.raises(dataclasses.FrozenInstanceError):
        wmds.PKY1 = 0.0  # type: ignore[misc]
    with pytest.raises(ValueError, match="FNOMIN"):
        dataclasses.replace(wmds, FNOMIN=0.0)
    with pytest.raises(ValueError, match="FZMIN"):
        dataclasses.replace(wmds, FZMIN=5000.0, FZMAX=1000.0)
    with pytest.raises(ValueError, match="FITTYP 7 is not supported"):
        dataclasses.replace(wmds, FITTYP=7)
    with pytest.raises(ValueError, match="NOMPRES must be positive"):
        dataclasses.replace(wmds, FITTYP=61)  # an MF 5.2 set has no pressures
    with pytest.raises(ValueError, match="alpha_star is an MF 6.x option"):
        dataclasses.replace(wmds, alpha_star=True)
    assert hash(wmds) == hash(read_tir(WMDS_TIRE_FILE))


def test_missing_peak_load_coefficients_give_finite_limits(wmds: TireParameters) -> None:
    # PKY2 or PTY2 absent from a file (default 0): the limits sin(2 atan(inf)) = 0 instead of a
    # division by zero (which plain Python would raise and numba would turn into inf)
    tire = dataclasses.replace(wmds, PKY2=0.0, PTY2=0.0)
    assert float(cornering_stiffness(tire, 4000.0)) == 0.0
    assert relaxation_lengths(tire.as_array(), 4000.0)[1] == 0.0
    outputs = steady_state_forces(tire, 4000.0, 0.05, np.linspace(-0.2, 0.2, 9), 0.0, 10.0)
    assert all(np.all(np.isfinite(out)) for out in outputs)
