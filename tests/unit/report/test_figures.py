"""Tests of pyrotwin.report.figures on small synthetic tables (no plant is built).

Each figure function must return a Figure with the expected axes, write a non-empty PNG
atomically (no temporary file left), tolerate missing data, and convert SI to display units
(temperatures: offset for absolute values only).
"""

from __future__ import annotations

import ast
import os
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pyrotwin.analysis.identify import sopdtz_step
from pyrotwin.constants import P_AMB
from pyrotwin.plant.signals import catalogue, relative_base
from pyrotwin.report import figures as F

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
SIZES = (-0.01, -0.005, 0.01, 0.005)
CAT = catalogue(1)

# (input, output) -> (K [SI/SI], tau1, tau2, tauz, taud)
MODELS = {
    ("P_ph", "X_O2_Ca"): (-2.0e-5, 30.0, 10.0, 5.0, 0.0),
    ("P_ph", "T_s_burn"): (-4.0e-3, 2000.0, 500.0, 0.0, 100.0),
    ("F_f_K", "T_s_burn"): (100.0, 2000.0, 19000.0, 1200.0, 160.0),
    # ("F_f_K", "X_O2_Ca") deliberately missing
}


def _step_frame(t_end: float = 4 * 3600.0, dt: float = 360.0, value: bool = True):
    t = np.arange(0.0, t_end + dt / 2, dt)
    rows = []
    for (inp, out), p in MODELS.items():
        z0 = CAT[out].nominal
        for s in SIZES:
            du = s * relative_base(inp, CAT[inp].nominal)
            c = sopdtz_step(t, *p) * du
            rows.append(
                pd.DataFrame(
                    {
                        "input": inp,
                        "output": out,
                        "size": s,
                        "t": t,
                        "value": z0 + c,
                        "centred": c,
                        "normalized": c / du,
                    }
                )
            )
    frame = pd.concat(rows, ignore_index=True)
    return frame if value else frame.drop(columns="value")


def _fits():
    return pd.DataFrame(
        [
            dict(input=i, output=o, K=p[0], tau1=p[1], tau2=p[2], tauz=p[3], taud=p[4])
            for (i, o), p in MODELS.items()
        ]
    )


def _assert_png(path: Path) -> None:
    assert path.is_file()
    data = path.read_bytes()
    assert len(data) > 1000 and data.startswith(PNG_MAGIC)
    others = [p.name for p in path.parent.iterdir() if p != path]
    assert others == [], f"left-over files: {others}"


def _texts(ax) -> list[str]:
    return [t.get_text() for t in ax.texts]


def _dashed_black(ax) -> list:
    return [ln for ln in ax.get_lines() if ln.get_linestyle() == "--" and ln.get_color() == "black"]


# --------------------------------------------------------------------------------------------
# display conventions


def test_display_temperatures_offset_only_for_absolute_values():
    assert F.to_display("T_s_burn", 1723.15) == pytest.approx(1450.0)
    assert F.to_display("T_s_burn", 5.0, delta=True) == pytest.approx(5.0)
    assert F.to_display("T_clinker", [373.15, 273.15]) == pytest.approx([100.0, 0.0])
    assert F.display("T_s_burn").unit == "°C" and F.display("T_s_burn").dunit == "K"
    assert F.axis_label("T_s_burn").endswith("[°C]")
    assert F.axis_label("T_s_burn", delta=True).endswith("[K]")


def test_display_other_conversions():
    assert F.to_display("P_ph", P_AMB - 6000.0) == pytest.approx(-6000.0)
    assert F.to_display("P_ph", 60.0, delta=True) == pytest.approx(60.0)
    assert F.to_display("X_O2_Ca", 0.0206) == pytest.approx(2.06)
    assert F.to_display("X_CaO", 0.91) == pytest.approx(91.0)
    assert F.to_display("v_grate", 0.0135) == pytest.approx(13.5)
    assert F.to_display("C3S", 0.641) == pytest.approx(64.1)
    assert F.to_display("heat_per_clinker", 3.04e6) == pytest.approx(3.04)
    assert F.to_display("F_f_K", 1.728) == pytest.approx(1.728)
    assert F.display("v_grate").unit == "mm/s" and F.display("X_O2_K").unit == "mol-%"
    # every catalogue signal the report shows has an entry
    for name in (*F.CV_ORDER, *F.INPUT_ORDER, "F_clink", "C3S", "free_lime", "T_exhaust"):
        assert name in F.DISPLAY
    # unknown names fall back to the name and the SI unit
    d = F.display("w_CaCO3")
    assert d.label == "w_CaCO3" and d.unit == "kg/kg" and d.conv.factor == 1.0


def test_module_does_not_import_matplotlib_at_top():
    tree = ast.parse(Path(F.__file__).read_text())
    for node in tree.body:
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            mod = node.module if isinstance(node, ast.ImportFrom) else node.names[0].name
            assert not (mod or "").startswith(("matplotlib", "pandas"))


# --------------------------------------------------------------------------------------------
# step responses


def test_step_grid_centred(tmp_path):
    path = tmp_path / "step.png"
    fig = F.step_response_grid(_step_frame(), _fits(), path=path)
    _assert_png(path)
    # rows: X_O2_Ca, T_s_burn (CV order); columns: P_ph, F_f_K (input order)
    assert len(fig.axes) == 4
    axes = np.array(fig.axes).reshape(2, 2)
    assert axes[0, 0].get_title() == F.display("P_ph").label
    assert "no data" in _texts(axes[0, 1])  # F_f_K -> X_O2_Ca missing
    assert "[mol-%]" in axes[0, 0].get_ylabel() and "[K]" in axes[1, 0].get_ylabel()
    # four sizes solid + one dashed model per size, in display units (ΔT in K, X in mol-%)
    ax = axes[1, 1]
    assert len(_dashed_black(ax)) == 4
    ends = sorted(ln.get_ydata()[-1] for ln in _dashed_black(ax))
    base = relative_base("F_f_K", CAT["F_f_K"].nominal)
    unit = sopdtz_step(4 * 3600.0, *MODELS[("F_f_K", "T_s_burn")])
    want = sorted(s * base * unit for s in SIZES)
    assert ends == pytest.approx(want, rel=1e-6)
    # the paired cell (F_f_K, T_s_burn) is framed thick, the others not
    assert ax.spines["left"].get_linewidth() > 2 * axes[1, 0].spines["left"].get_linewidth()
    # linear time in hours (horizon 4 h > 2 h)
    assert axes[1, 0].get_xlabel() == "time [h]"
    assert axes[1, 0].get_xlim() == pytest.approx((0.0, 4.0))


def test_step_grid_normalized_one_model_line_and_units():
    fig = F.step_response_grid(_step_frame(), _fits(), normalized=True)
    axes = np.array(fig.axes).reshape(2, 2)
    ax = axes[0, 0]  # P_ph -> X_O2_Ca: mol-% per Pa
    dashed = _dashed_black(ax)
    assert len(dashed) == 1
    K = MODELS[("P_ph", "X_O2_Ca")][0]
    assert dashed[0].get_ydata()[-1] == pytest.approx(K * 100.0, rel=1e-3)
    assert "per Pa" in ax.get_title()
    assert "per kg/s" in axes[0, 1].get_title()
    solid = [ln for ln in ax.get_lines() if ln.get_linestyle() == "-" and len(ln.get_xdata()) > 2]
    assert len(solid) == 4
    colours = {ln.get_color() for ln in solid}
    assert colours == {"tab:blue", "tab:red", "tab:green", "tab:purple"}


def test_step_grid_from_value_column_only():
    """step_tests.csv has input, output, size, t, value: centred and Δu are derived."""
    frame = _step_frame()[["input", "output", "size", "t", "value"]]
    fig = F.step_response_grid(frame, _fits(), normalized=True)
    ax = np.array(fig.axes).reshape(2, 2)[1, 1]  # F_f_K -> T_s_burn: K per kg/s
    solid = [ln for ln in ax.get_lines() if ln.get_linestyle() == "-" and len(ln.get_xdata()) > 2]
    want = sopdtz_step(4 * 3600.0, *MODELS[("F_f_K", "T_s_burn")])
    for ln in solid:
        assert ln.get_ydata()[-1] == pytest.approx(want, rel=1e-9)


def test_step_grid_explicit_names_missing_data_and_log_time(tmp_path):
    frame = _step_frame(t_end=1800.0, dt=36.0)
    fits = _fits()
    fits.loc[0, "tau1"] = np.nan  # a failed fit: no model line, no error
    fig = F.step_response_grid(
        frame,
        fits,
        inputs=["P_ph", "F_1st"],
        outputs=["X_O2_Ca", "X_O2_K"],
        time_scale="log",
        path=tmp_path / "fast.png",
    )
    _assert_png(tmp_path / "fast.png")
    axes = np.array(fig.axes).reshape(2, 2)
    assert _dashed_black(axes[0, 0]) == []
    for ax in (axes[0, 1], axes[1, 0], axes[1, 1]):
        assert "no data" in _texts(ax)
    assert axes[0, 0].get_xscale() == "log"
    assert "[s]" in axes[1, 0].get_xlabel()


def test_step_grid_crop_and_du_mapping():
    frame = _step_frame()
    du = {("P_ph", s): 2.0 * s for s in SIZES}  # Pa; overrides centred/normalized
    fig = F.step_response_grid(frame, _fits(), t_max={"P_ph": 3600.0}, du=du)
    axes = np.array(fig.axes).reshape(2, 2)
    assert axes[0, 0].get_xlim() == pytest.approx((0.0, 1.0))
    assert axes[0, 1].get_xlim() == pytest.approx((0.0, 4.0))
    ends = sorted(ln.get_ydata()[-1] for ln in _dashed_black(axes[0, 0]))
    K, *rest = MODELS[("P_ph", "X_O2_Ca")]
    assert ends == pytest.approx(
        sorted(K * 2 * s * 100 * sopdtz_step(3600.0, 1, *rest) for s in SIZES), rel=1e-6
    )


def test_step_grid_bad_input():
    with pytest.raises(ValueError, match="size"):
        F.step_response_grid(pd.DataFrame({"input": [], "output": [], "t": []}))
    with pytest.raises(ValueError, match="time_scale"):
        F.step_response_grid(_step_frame(), time_scale="sqrt")
    with pytest.raises(ValueError, match="tauz"):
        F.step_response_grid(_step_frame(), _fits().drop(columns="tauz"))


def test_step_grid_full_paper_size_renders(tmp_path):
    frame = _step_frame(t_end=10 * 3600.0, dt=720.0)
    inputs = list(F.INPUT_ORDER)
    outputs = list(F.CV_ORDER)
    fig = F.step_response_grid(
        frame, _fits(), inputs=inputs, outputs=outputs, path=tmp_path / "grid.png"
    )
    _assert_png(tmp_path / "grid.png")
    assert len(fig.axes) == 42
    w, h = fig.get_size_inches()
    assert 17 <= w <= 23 and 11 <= h <= 15


# --------------------------------------------------------------------------------------------
# closed loop


def _run(speed: float, t_end_h: float = 10.0, dt: float = 120.0):
    t = np.arange(0.0, t_end_h * 3600.0 + 1, dt)
    d = {"t": t}
    for k, name in enumerate(F.CV_ORDER):
        z0 = CAT[name].nominal
        r = np.where(t < 1800.0, z0, z0 * (1 + 0.01 * (-1) ** k))
        d[name] = r + (z0 - r) * np.exp(-np.maximum(t - 1800.0, 0) / (speed * 3600.0))
        d[f"r_{name}"] = r
    for k, m in enumerate(("P_ph", "F_f_Ca", "F_f_K", "F_1st", "F_cool", "v_grate")):
        u0 = CAT[m].nominal
        d[m] = u0 + 0.02 * abs(relative_base(m, u0)) * np.sin(k + t / (speed * 8000.0))
    d["C3S"] = 0.641 + 0.01 * np.tanh(t / (speed * 10000.0))
    d["free_lime"] = 0.012 - 0.002 * np.tanh(t / (speed * 10000.0))
    return pd.DataFrame(d)


def test_closed_loop_figure(tmp_path):
    runs = {"IMC": _run(0.3), "manual": _run(2.0)}
    lims = {"F_1st": (0.5, CAT["F_1st"].nominal * 1.01), "F_f_K": (0.0, 3.0)}
    path = tmp_path / "cl.png"
    fig = F.closed_loop_figure(runs, t_max_h=5, mv_limits=lims, title="5 h", path=path)
    _assert_png(path)
    assert len(fig.axes) == 6 + 6 + 2  # unused KPI rows are removed
    by_label = {ax.get_ylabel(): ax for ax in fig.axes}
    ax = by_label[F.axis_label("T_s_burn")]
    assert ax.get_xlim() == pytest.approx((0.0, 5.0))
    styles = [(ln.get_color(), ln.get_linestyle()) for ln in ax.get_lines()]
    assert ("tab:blue", "-") in styles and ("tab:orange", "--") in styles
    # the set-point in °C, as a step line
    sp = [ln for ln in ax.get_lines() if ln.get_color() == "black"]
    assert len(sp) == 1 and sp[0].get_drawstyle() == "steps-post"
    assert np.nanmax(sp[0].get_ydata()) == pytest.approx(1723.15 - 273.15, abs=1e-6)
    # F_1st's upper limit is near the data (drawn), F_f_K's 0 and 3 kg/s are far (not drawn)
    f1 = by_label[F.axis_label("F_1st")]
    assert any(ln.get_linestyle() == ":" for ln in f1.get_lines())
    fk = by_label[F.axis_label("F_f_K")]
    assert not any(ln.get_linestyle() == ":" for ln in fk.get_lines())
    assert by_label[F.axis_label("P_ph")].get_ylim()[0] < 0  # gauge pressure
    assert all(ax.get_xlabel() in ("", "time [h]") for ax in fig.axes)


def test_closed_loop_missing_signals_and_setpoint_argument():
    a = _run(0.3).drop(columns=["X_CaO", "r_X_CaO"])
    b = _run(2.0)
    fig = F.closed_loop_figure(
        {"A": a, "B": b},
        kpis=("C3S", "free_lime", "heat_per_clinker"),
        setpoints={"h_bed": 0.5},
    )
    assert len(fig.axes) == 6 + 6 + 3
    by_label = {ax.get_ylabel(): ax for ax in fig.axes}
    assert "no data" in _texts(by_label[F.axis_label("heat_per_clinker")])
    assert len(by_label[F.axis_label("X_CaO")].get_lines()) >= 1  # run B only
    with pytest.raises(ValueError, match="'t'"):
        F.closed_loop_figure({"A": a.drop(columns="t")})
    with pytest.raises(ValueError, match="empty"):
        F.closed_loop_figure({})


# --------------------------------------------------------------------------------------------
# RGA


ROWS = ["X_O2_Ca", "X_CaO", "X_O2_K", "T_s_burn", "F_clink", "T_clinker", "h_bed"]
COLS = ["v_grate", "P_ph", "F_feed", "F_f_Ca", "F_f_K", "F_1st", "F_cool"]


def test_rga_figure(tmp_path):
    rng = np.random.default_rng(0)
    L = rng.normal(size=(7, 7)) * 5
    L[3, 2] = 0.0
    pi = [("h_bed", "v_grate"), ("X_O2_Ca", "P_ph"), ("F_clink", "F_feed")]
    rg = [("h_bed", "v_grate"), ("X_CaO", "F_1st", 3.87), ("F_feed", "F_clink")]  # swapped ok
    path = tmp_path / "rga.png"
    fig = F.rga_figure(L, ROWS, COLS, pairings={"PI": pi, "RGA": rg}, path=path)
    _assert_png(path)
    assert len(fig.axes) == 2  # table + colour bar
    ax = fig.axes[0]
    assert len(ax.texts) == 49
    edges = {p.get_edgecolor()[:3] for p in ax.patches}
    from matplotlib.colors import to_rgb

    assert {to_rgb("tab:blue"), to_rgb("tab:red"), to_rgb("darkorange")} <= edges
    assert len(ax.patches) == 4  # (h_bed, v_grate) and (F_clink, F_feed) shared

    w = np.logspace(-5, 0, 50)
    diag = {"P_ph–X_O2_Ca": 1 + 2 / (1 + 1j * w * 100), "v_grate-h_bed": np.ones(50)}
    df = pd.DataFrame(L, index=ROWS, columns=COLS)
    fig = F.rga_figure(df, omega=w, diag=diag)
    assert len(fig.axes) == 3
    assert fig.axes[1].get_xscale() == "log"
    labels = fig.axes[1].get_legend_handles_labels()[1]
    assert F.display("P_ph").label + "–" + F.display("X_O2_Ca").label in labels


def test_rga_figure_bad_input():
    with pytest.raises(ValueError, match="not an \\(output, input\\)"):
        F.rga_figure(np.eye(2), ["a", "b"], ["c", "d"], pairings={"x": [("a", "zz")]})
    with pytest.raises(ValueError, match="shape"):
        F.rga_figure(np.eye(2), ["a"], ["c", "d"])
    with pytest.raises(ValueError, match="omega"):
        F.rga_figure(np.eye(2), ["a", "b"], ["c", "d"], omega=[1.0, 2.0], diag={"a": [1.0]})


# --------------------------------------------------------------------------------------------
# responsiveness


def test_responsiveness_figure(tmp_path):
    vals = np.array([[0.005, 0.05, 0.5], [5.0, 50.0, np.nan]])
    table = pd.DataFrame(vals, index=["X_O2_Ca", "T_s_burn"], columns=["P_ph", "F_f_K", "F_feed"])
    path = tmp_path / "resp.png"
    fig = F.responsiveness_figure(table, path=path)
    _assert_png(path)
    assert len(fig.axes) == 2
    ax, cb = fig.axes
    classes = ax.images[0].get_array()
    assert classes[0].tolist() == [0, 1, 2] and classes[1, :2].tolist() == [3, 4]
    assert bool(np.ma.getmaskarray(classes)[1, 2])
    assert "no data" in _texts(ax)
    assert "0.50" in _texts(ax) and "50" in _texts(ax)
    ticks = [t.get_text() for t in cb.get_yticklabels()]
    assert ticks == ["< 0.01 %", "0.01–0.1 %", "0.1–1 %", "1–10 %", "≥ 10 %"]
    assert ax.get_xticklabels()[1].get_text() == F.display("F_f_K").label


def test_responsiveness_bad_input():
    t = pd.DataFrame([[-1.0]], index=["h_bed"], columns=["v_grate"])
    with pytest.raises(ValueError, match="negative"):
        F.responsiveness_figure(t)
    with pytest.raises(ValueError, match="bins"):
        F.responsiveness_figure(t.abs(), bins=(1.0, 0.1))


# --------------------------------------------------------------------------------------------
# saving


def test_save_figure_atomic(tmp_path):
    fig = F.responsiveness_figure(pd.DataFrame([[1.0]], index=["h_bed"], columns=["v_grate"]))
    out = F.save_figure(fig, tmp_path / "sub" / "a")  # folder made, suffix added
    assert out == tmp_path / "sub" / "a.png"
    _assert_png(out)
    umask = os.umask(0)
    os.umask(umask)
    assert out.stat().st_mode & 0o777 == 0o666 & ~umask
    with pytest.raises(ValueError):
        F.save_figure(fig, tmp_path / "sub" / "b.nosuchformat")
    assert sorted(p.name for p in (tmp_path / "sub").iterdir()) == ["a.png"]


def test_step_grid_accepts_objects_with_to_frame():
    class Tests:
        du = {("P_ph", s): 2.0 * s for s in SIZES}

        def to_frame(self):
            return _step_frame()

    class Fits:
        def to_frame(self):
            return _fits()

    fig = F.step_response_grid(Tests(), Fits(), t_max=3600.0)
    ax = np.array(fig.axes).reshape(2, 2)[0, 0]
    ends = sorted(ln.get_ydata()[-1] for ln in _dashed_black(ax))
    K, *rest = MODELS[("P_ph", "X_O2_Ca")]
    unit = sopdtz_step(3600.0, K, *rest)
    assert ends == pytest.approx(sorted(2 * s * 100 * unit for s in SIZES), rel=1e-6)
