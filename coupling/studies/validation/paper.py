"""Case 1: the paper reproduced with the front end alone (Demirel & Frimpong, MARION 7620, Table 1).

Runs ``python -m mechanism.run configs/marion7620.yaml`` three ways (see :func:`paper_runs`) and
compares the time series with the numbers the paper reports in Section 5: closure error (Fig. 4), alpha4 and alpha6 (Fig. 6), rope rates (Fig. 8,
Table 1) and the force peaks with their times (Figs. 9-10). Figures are drawn in the manner of the
paper's Figures 4 and 6-13 from the columns the mechanism wrote.
"""
from __future__ import annotations

from pathlib import Path

import mechanism as mech
import numpy as np

from coupling.studies.validation import plotting
from coupling.io.files import read_csv
from coupling.studies.validation.data import REPO, need, read_json, run_module
from coupling.studies.validation.report import Measured
from coupling.studies.validation.runner import Context, case_group


# Payload estimate (REFERENCES.md, Machine scale): a Bucyrus 8750's 84.1 m^3 bucket carries 136.5 t,
# i.e. about 1.62 t per rated m^3; the MARION 7620 bucket is rated 15-27 m^3 (paper, Sec. 5).
PAYLOAD_T_PER_M3 = 136.5 / 84.1           # t / m^3
BUCKET_M3 = (15.0, 27.0)                  # m^3


def payload_weight_range_N(gravity_m_s2: float) -> tuple[float, float]:
    """Payload weight W = rho_payload V g [N] for the rated bucket volumes (g in m/s^2)."""
    return tuple(PAYLOAD_T_PER_M3 * 1000.0 * v * gravity_m_s2 for v in BUCKET_M3)


def _peak(t: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    i = int(np.nanargmax(y))
    return float(y[i]), float(t[i])


def _rate(t: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Rope rate dr/dt [m/s] by second-order central differences of the recorded length."""
    return np.gradient(r, t)


def _run(ctx: Context, name: str, config: Path, extra: list[str]) -> tuple[dict, dict, Path]:
    out = ctx.work_dir / f"paper_{name}"
    run_module("mechanism.run", [config, "--out", out, "--no-plots", *extra], timeout_s=600, log=ctx.log)
    ts = read_csv(out / "timeseries.csv")
    summary = read_json(out / "summary.json") if (out / "summary.json").is_file() else {}
    need(ts, "t_s", "r4_m", "r6_m", "alpha4_rad_s2", "alpha6_rad_s2", "closure_error_m",
         "hoist_tension_N", "drag_tension_N", "load_fx_N", "load_fy_N")
    return ts, summary, out


def _held_config(config: Path, work: Path) -> Path:
    """The paper config with the rigging attitude held (alpha5 = 0, omega5 = 0) instead of Table 1's
    alpha5 = 0.05 rad/s^2, which turns the rigging by 10 rad in 20 s (docs/MECHANISM.md)."""
    import yaml

    d = yaml.safe_load(config.read_text())
    d.setdefault("prescribed", {})["alpha5_rad_s2"] = 0.0
    d.setdefault("initial", {})["omega5_rad_s"] = 0.0
    p = work / "marion7620_held.yaml"
    p.write_text(yaml.safe_dump(d, sort_keys=False))
    return p


def _rel(p: Path) -> str:
    p = Path(p)
    return str(p.relative_to(REPO)) if p.is_relative_to(REPO) else p.name


@case_group("paper", [
    ("paper.closure_error", "Maximum loop-closure error |E| (Eq. 10), 20 s Table 1 run, RK45"),
    ("paper.alpha4", "Hoist-rope angular acceleration alpha4 (Fig. 6), rigging attitude held"),
    ("paper.alpha6", "Drag-rope angular acceleration alpha6 (Fig. 6), rigging attitude held"),
    ("paper.hoist_rate_change", "Change of hoist rope speed over the run (Table 1: r4'' = 0.01 m/s^2)"),
    ("paper.drag_rate_change", "Change of drag rope speed over the run (Table 1: r6'' = -0.03 m/s^2)"),
    ("paper.hoist_speed_peak", "Peak hoist rope speed (Sec. 5 body: 0.75 m/s)"),
    ("paper.drag_speed_peak", "Peak drag rope speed (Sec. 5 body: 0.85 m/s)"),
    ("paper.cutting_peak", "Peak horizontal cutting resistance on the bucket (Fig. 9: ~100 kN)"),
    ("paper.cutting_peak_time", "Time of the cutting-resistance peak (Fig. 9: 2.5 s)"),
    ("paper.drag_peak", "Peak drag rope tension (Fig. 10: ~200 kN)"),
    ("paper.drag_peak_time", "Time of the drag-tension peak (Fig. 10: 20 s)"),
    ("paper.hoist_peak", "Peak hoist rope tension (Fig. 10: ~75 kN)"),
    ("paper.hoist_peak_time", "Time of the hoist-tension peak (Fig. 10: 15 s)"),
])
def paper_runs(ctx: Context) -> dict[str, Measured]:
    """Three 20 s runs of ``python -m mechanism.run``: (A) the paper's Table 1 exactly (prescribed
    rope motion and rigging spin, RK45, no soil load); (B) the same with the rigging attitude held;
    (C) the physical dig (winch drives, free rigging, McKyes load with payload weight)."""
    config = Path(ctx.options.get("paper_config") or REPO / "configs" / "marion7620.yaml")
    if not config.is_file():
        raise FileNotFoundError(f"mechanism config {config} not found (issue 3 provides it)")
    A, sA, _ = _run(ctx, "table1", config, [])
    held = _held_config(config, ctx.work_dir)
    B, sB, _ = _run(ctx, "held", held, [])
    phys = ["--mode", "motors", "--theta5-mode", "free", "--load", "mckyes"]
    C, sC, _ = _run(ctx, "physical", config, phys)
    cmd = f"python -m mechanism.run {_rel(config)}"
    runA = {"command": cmd, "mode": sA.get("mode", "prescribed"), "theta5": sA.get("theta5_mode", "prescribed"),
            "integration": sA.get("integration_method"), "dt_s": sA.get("dt_s"),
            "duration_s": float(A["t_s"][-1] - A["t_s"][0]), "load": "none"}
    runB = dict(runA, command=cmd + " with prescribed.alpha5_rad_s2 = 0, initial.omega5_rad_s = 0")
    runC = {"command": f"{cmd} {' '.join(phys)}", "mode": sC.get("mode"), "theta5": sC.get("theta5_mode"),
            "integration": sC.get("integration_method"), "duration_s": float(C["t_s"][-1] - C["t_s"][0]),
            "load": "McKyes at the teeth + payload weight", "final_payload_m3": sC.get("final_payload_m3")}
    figs = _figures(A, B, C, ctx.fig_dir)
    res: dict[str, Measured] = {}
    t = A["t_s"]
    res["paper.closure_error"] = Measured(
        float(np.nanmax(A["closure_error_m"])), runA, figures=[figs["fig4"]],
        note="Paper's maximum: 4e-8 m (Sec. 5, Fig. 4). Ours is far smaller because RK45 restarts every "
             "0.01 s step from a closed loop; a single RK45 call over 20 s at MATLAB-like tolerances "
             "drifts to 8.6e-5 (rtol 1e-6) to 0.31 m (rtol 1e-3) (docs/MECHANISM.md), so the paper's "
             "4e-8 m implies tolerances near 1e-7.")

    for key, col in (("paper.alpha4", "alpha4_rad_s2"), ("paper.alpha6", "alpha6_rad_s2")):
        a, a_spin = B[col], A[col]
        res[key] = Measured(float(np.nanmedian(a)), runB, figures=[figs["fig6_held"], figs["fig6"]],
                            note=f"Median over the held-attitude run; band {np.nanmin(a):.3g} to "
                                 f"{np.nanmax(a):.3g} rad/s^2. With Table 1's rigging spin (alpha5 = 0.05 "
                                 f"rad/s^2, 10 rad in 20 s) the band is {np.nanmin(a_spin):.3g} to "
                                 f"{np.nanmax(a_spin):.3g} rad/s^2, two orders above the paper, so the "
                                 "paper's Fig. 6 cannot come from a spinning rigging. The paper gives neither "
                                 "R1 nor the initial rope lengths; the geometry is this project's "
                                 "reconstruction (configs/marion7620.yaml).")

    v4 = A["r4_dot_m_s"] if "r4_dot_m_s" in A else _rate(t, A["r4_m"])
    v6 = A["r6_dot_m_s"] if "r6_dot_m_s" in A else _rate(t, A["r6_m"])
    T = float(t[-1] - t[0])
    # Table 1: r4'' = 0.01 m/s^2, r6'' = -0.03 m/s^2 held over the run => dv = a T [m/s]
    res["paper.hoist_rate_change"] = Measured(float(v4[-1] - v4[0]), runA, reference_value=0.01 * T,
                                              figures=[figs["fig8"]],
                                              note=f"hoist rope speed {v4[0]:.3f} -> {v4[-1]:.3f} m/s")
    res["paper.drag_rate_change"] = Measured(float(v6[-1] - v6[0]), runA, reference_value=-0.03 * T,
                                             figures=[figs["fig8"]],
                                             note=f"drag rope speed {v6[0]:.3f} -> {v6[-1]:.3f} m/s")
    res["paper.hoist_speed_peak"] = Measured(float(np.nanmax(np.abs(v4))), runA, figures=[figs["fig8"]])
    res["paper.drag_speed_peak"] = Measured(
        float(np.nanmax(np.abs(v6))), runA, figures=[figs["fig8"]],
        note="The paper's sentence 'linear change in both drag and hoist ropes are 0.85 m/sec and 0.75 "
             "m/sec' is read as peak speeds. Table 1 is not self-consistent for the drag rope: its speed "
             "range is -0.7 to -0.5 m/s, but -0.03 m/s^2 held for 20 s changes the speed by 0.6 m/s, so "
             "starting at -0.5 m/s it ends at -1.1 m/s.")

    tc = C["t_s"]
    cut = np.abs(C["load_fx_N"])          # horizontal load: the McKyes cutting resistance (weight is vertical)
    c_pk, c_t = _peak(tc, cut)
    d_pk, d_t = _peak(tc, C["drag_tension_N"])
    h_pk, h_t = _peak(tc, C["hoist_tension_N"])
    g = mech.load_model(config).gravity_m_s2          # m/s^2, the config's mechanism model's g
    wlo, whi = payload_weight_range_N(g)
    m_b = sC.get("geometry", {}).get("bucket_mass_kg")
    load_note = ("Physical run (C): Table 1 prescribes a rigging spin that would drive the teeth through the "
                 "bank, so the force peaks come from the winch-driven dig with the analytic McKyes load, not "
                 "from the paper's DEM; the histories differ in shape.")
    res["paper.cutting_peak"] = Measured(c_pk, runC, figures=[figs["fig9"], figs["fig7"]],
                                         note=load_note + " The paper's abstract gives 200 kN for cutting and "
                                              "100 kN for drag; its body (used here) gives the reverse.")
    res["paper.cutting_peak_time"] = Measured(c_t, runC, figures=[figs["fig9"]])
    res["paper.drag_peak"] = Measured(d_pk, runC, figures=[figs["fig10"], figs["fig13"], figs["fig11"]],
                                      note=load_note)
    res["paper.drag_peak_time"] = Measured(d_t, runC, figures=[figs["fig10"]])
    res["paper.hoist_peak"] = Measured(
        h_pk, runC, figures=[figs["fig10"], figs["fig12"]],
        note=(f"A 15-27 m^3 bucket's payload alone weighs {wlo / 1e3:.0f}-{whi / 1e3:.0f} kN (1.62 t per "
              "rated m^3, REFERENCES.md)"
              + (f", and the empty bucket with rigging of this config ({m_b / 1e3:.0f} t) another "
                 f"{m_b * g / 1e3:.0f} kN" if m_b else "")
              + ". A 75 kN hoist peak (and the paper's 45 kN maximum hoist tension, Fig. 12) cannot carry a "
                "full bucket: it can only belong to the dig phase with the drag rope taking most of the "
                "load, or to a per-rope or scaled quantity the paper does not state. A model that lifts the "
                "payload on the hoist rope must exceed it, as this one does by design."))
    res["paper.hoist_peak_time"] = Measured(h_t, runC, figures=[figs["fig10"]])
    return res


def _figures(A: dict, B: dict, C: dict, fig_dir: Path) -> dict[str, str]:
    """Figures in the manner of the paper's Figs. 4 and 6-8 (Table 1 run A; Fig. 6 also for the
    held-attitude run B, with the paper's bands) and 9-13 (physical run C); only columns that exist
    are drawn."""
    figs = {}
    fig, ax = plotting.new(2, 1, size=(6.4, 5.4), sharex=True)
    for a, col, band in ((ax[0, 0], "alpha4_rad_s2", (1.06e-3, 1.08e-3)), (ax[1, 0], "alpha6_rad_s2", (-1.3e-3, -0.75e-3))):
        a.plot(B["t_s"], B[col], label=f"{col}, attitude held (run B)")
        a.axhspan(*band, color="tab:red", alpha=0.2, label="paper, Fig. 6")
        a.set_ylabel(col.replace("_rad_s2", " [rad/s^2]"))
        a.grid(alpha=0.3)
        a.legend(fontsize=7)
    ax[1, 0].set_xlabel("t [s]")
    ax[0, 0].set_title("Rope angular accelerations with the rigging attitude held vs the paper", fontsize=10)
    figs["fig6_held"] = plotting.save(fig, fig_dir / "paper_fig6_held.png")

    def panel(key, title, ts, groups):
        t = ts["t_s"]
        fig, ax = plotting.new(len(groups), 1, size=(6.4, 2.4 * len(groups) + 0.6), sharex=True)
        for a, (ylabel, cols, scale) in zip(ax[:, 0], groups):
            for c in cols:
                if c in ts:
                    a.plot(t, ts[c] * scale, label=c)
            a.set_ylabel(ylabel)
            a.grid(alpha=0.3)
            if len(cols) > 1:
                a.legend(fontsize=7)
        ax[-1, 0].set_xlabel("t [s]")
        ax[0, 0].set_title(title, fontsize=10)
        figs[key] = plotting.save(fig, fig_dir / f"paper_{key}.png")

    panel("fig4", "Loop-closure error, Table 1 run (cf. paper Fig. 4)", A, [("|E| [m]", ["closure_error_m"], 1.0)])
    panel("fig6", "Rope angular accelerations, Table 1 run (cf. Fig. 6)", A,
          [("alpha4 [rad/s^2]", ["alpha4_rad_s2"], 1.0), ("alpha6 [rad/s^2]", ["alpha6_rad_s2"], 1.0)])
    fig, ax = plotting.new()
    for ts, lab in ((A, "Table 1 run"), (C, "physical dig")):
        if "bucket_x_m" in ts and "bucket_y_m" in ts:
            ax[0, 0].plot(ts["bucket_x_m"], ts["bucket_y_m"], label=lab)
            ax[0, 0].plot(ts["bucket_x_m"][:1], ts["bucket_y_m"][:1], "ko", ms=3)
    ax[0, 0].legend()
    ax[0, 0].set_xlabel("bucket x [m]")
    ax[0, 0].set_ylabel("bucket y [m]")
    ax[0, 0].set_aspect("equal", adjustable="datalim")
    ax[0, 0].set_title("Bucket trajectory (cf. Fig. 7)", fontsize=10)
    figs["fig7"] = plotting.save(fig, fig_dir / "paper_fig7.png")
    A = dict(A)
    if "r4_dot_m_s" not in A:
        A["r4_dot_m_s"] = _rate(A["t_s"], A["r4_m"])
        A["r6_dot_m_s"] = _rate(A["t_s"], A["r6_m"])
    panel("fig8", "alpha4 and rope rates, Table 1 run (cf. Fig. 8)", A,
          [("alpha4 [rad/s^2]", ["alpha4_rad_s2"], 1.0), ("rope rate [m/s]", ["r4_dot_m_s", "r6_dot_m_s"], 1.0)])
    C = dict(C)
    C["cutting_resistance_N"] = np.abs(C["load_fx_N"])
    panel("fig9", "Cutting resistance, physical dig (cf. Fig. 9)", C,
          [("force [kN]", ["cutting_resistance_N", "load_fy_N"], 1e-3)])
    panel("fig10", "Rigging dynamics: rope tensions, physical dig (cf. Fig. 10)", C,
          [("tension [kN]", ["drag_tension_N", "hoist_tension_N"], 1e-3)])
    panel("fig11", "Boom forces, physical dig (cf. Fig. 11)", C,
          [("force [kN]", ["F12x_N", "F12y_N", "F32x_N", "F32y_N", "pendant_x_N", "pendant_y_N"], 1e-3)])
    panel("fig12", "Hoist rope forces, physical dig (cf. Fig. 12)", C,
          [("force [kN]", ["F34x_N", "F34y_N", "F54x_N", "F54y_N"], 1e-3)])
    panel("fig13", "Drag rope forces, physical dig (cf. Fig. 13)", C,
          [("force [kN]", ["F56x_N", "F56y_N", "F16x_N", "F16y_N"], 1e-3)])
    return figs
