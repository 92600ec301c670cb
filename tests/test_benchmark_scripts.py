"""The benchmark scripts run, and their like-for-like claim holds on a small case: acausal's BDF takes the
steps scipy's BDF takes on the same compiled model."""

import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _load(name):
    spec = importlib.util.spec_from_file_location(name, ROOT / "benchmarks" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_models_bdf_script_on_msl_first(capsys):
    _load("models_bdf").main(["--only", "msl.first", "--repeat", "1"])
    rows = [line.split() for line in capsys.readouterr().out.splitlines() if line.startswith("msl.first")]
    assert [r[1] for r in rows] == ["acausal", "scipy", "Radau"]
    steps = {r[1]: int(r[3]) for r in rows}
    assert abs(steps["acausal"] - steps["scipy"]) <= 0.02 * steps["scipy"]
    assert all(float(r[-1]) < 1e-4 for r in rows)            # end-state error against the tight Radau run


def test_models_bdf_scan_on_msl_first(capsys):
    """--scan: BDF at 1, 0.1, 0.01 x the model's rtol, Radau at 100, 10, 1 x; a tighter rtol takes more steps."""
    _load("models_bdf").main(["--only", "msl.first", "--repeat", "1", "--scan"])
    rows = [line.split() for line in capsys.readouterr().out.splitlines() if line.startswith("msl.first")]
    assert [r[1] for r in rows] == ["BDF@1x", "BDF@0.1x", "BDF@0.01x", "Radau@100x", "Radau@10x", "Radau@1x"]
    steps = [int(r[3]) for r in rows]
    assert steps[0] < steps[2] and steps[3] < steps[5]


def test_failure_paths_script_ends_every_case_with_its_error(capsys):
    """Each case raises (or returns) what it is built for, or the script stops with an AssertionError; the
    times are printed, not asserted."""
    _load("failure_paths").main(["--repeat", "1"])
    out = capsys.readouterr().out.splitlines()
    names = [line.split()[0] for line in out if line.rstrip().endswith(("PASS", "MISS"))]
    assert names == ["chattering", "zeno", "relay", "bdf_blowup", "bdf_nan_start", "coupled_clutches_baseline"]


def test_sweep_script_small(capsys):
    rows = _load("sweep").main(["--cases", "6", "--t-end", "0.3", "--only", "serial", "processes"])
    out = capsys.readouterr().out
    assert [r[0] for r in rows] == ["serial", "processes"]
    assert all(r[2] == 6 and r[3] == 0 for r in rows)             # 6 cases each, none failed
    assert rows[1][6] == "yes"                                    # processes: the serial table, bit for bit
    assert all(0 < r[8] < r[4] and 0 < r[9] <= 1.05 for r in rows)  # CPU per case below the wall time, share <= 1
    assert "cases/s" in out and out.count("\nserial ") == 1


def test_peers_script_smallest_sizes(capsys):
    """B1 at N = 10 and B4, one process per figure: every tool's error against the exact solutions is small
    (the exact chain state comes from the matrix exponential in the script, B4 from the shared README)."""
    peers = _load("peers")
    res = peers.main(["--quick", "--sizes", "10", "--no-models"])
    out = capsys.readouterr().out
    b1 = res["b1"][10]
    assert set(b1) == {"acausal", "acausal_cvodes", "acausal_rk45", "casadi", "numpy"}
    assert b1["acausal"]["method"] == b1["acausal_cvodes"]["method"] == "CVODES"
    assert b1["acausal_rk45"]["method"] == "RK45"
    assert set(res["b4"]) == {"acausal", "acausal_rk45", "acausal_solve_ivp", "numpy"}
    assert all(r["err"] < 5e-4 for r in b1.values())
    assert b1["acausal"]["err"] <= 1.5 * b1["casadi"]["err"]
    for tool, r in res["b4"].items():
        assert len(r["switches"]) == 6, tool
        assert max(abs(a - b) for a, b in zip(r["switches"], peers.B4_SWITCHES)) < 1e-4, tool
        assert abs(r["w1"] - peers.B4_W_END) < 1e-4 * peers.B4_W_END, tool
    assert "ratio acausal/CasADi" in out and "ratio acausal/numpy" in out
    # the exact reference is independent of every tool: it agrees with a tight DOP853 run of the numpy rhs
    import numpy as np
    from scipy.integrate import solve_ivp
    sol = solve_ivp(peers._chain_numpy_rhs(3), (0.0, 1.0), np.zeros(6), method="DOP853", rtol=1e-12, atol=1e-14)
    assert peers.chain_error(sol.y[:, -1], peers.chain_exact(3)) < 1e-9


def test_jit_segments_script_on_msl_first(capsys):
    """The compiled and the Python RK45 segments on msl.first: the same steps, the end states to round-off."""
    import pytest
    from acausal.simulate.jit import numba_available
    if not numba_available():
        pytest.skip("numba is not installed")
    _load("jit_segments").main(["--only", "msl.first", "--repeat", "1"])
    row = next(line.split() for line in capsys.readouterr().out.splitlines() if line.startswith("msl.first"))
    assert row[1] == "RK45"
    assert row[3] == row[5] and int(row[3]) > 100                   # steps: Python / compiled
    assert float(row[row.index("d(x") + 2]) < 1e-9


def test_event_overhead_phases_on_b4(capsys):
    """The phase split of B4: each phase once per segment / event instant / call, and the parts inside
    the whole (nested times are inclusive)."""
    _load("event_overhead").main(["--phases", "--models", "b4", "--repeat", "2"])
    rows = {}
    for line in capsys.readouterr().out.splitlines()[2:]:
        label, rest = line.strip().rsplit(" ms", 1)
        *words, ms = label.split()
        rows[" ".join(words)] = (float(ms), float(rest.strip(" ()")))
    assert rows["segments"][1] == 8 and rows["event instants"][1] == 7 and rows["initial values"][1] == 1
    assert rows["guard set-up"][1] == rows["segments"][1]
    parts = rows["initial values"][0] + rows["segments"][0] + rows["event instants"][0] + rows["output assembly"][0]
    assert parts <= rows["simulate (whole)"][0]
    assert rows["guard set-up"][0] + rows["kernel call"][0] <= rows["segments"][0]


def test_run_settings_script_on_msl_first(capsys):
    """RUN, then RK45 and BDF with RUN's max_step and without; every setting ends near the tight reference."""
    rows = _load("run_settings").main(["--models", "msl.first", "--repeat", "1"])
    labels = [r["setting"] for r in rows]
    assert labels[0] == "RUN" and len(labels) == len(set(labels)) >= 4
    assert {lab.split()[0] for lab in labels[1:]} == {"RK45", "BDF"}
    assert all(r["err"] < 1e-4 and r["event_dev"] == 0.0 and r["steps"] > 0 for r in rows)
    # the trajectory error is over the whole run, so it is at least the end-state error
    assert all(r["err"] <= r["traj"] < 1e-3 for r in rows)
    assert "msl.first" in capsys.readouterr().out


def test_run_settings_looser_tolerances(capsys):
    """--rtols adds RUN at each rtol (atol scaled with it). On msl.first RUN's max_step (1e-3 s, 1 s) sets every
    step, so a looser rtol takes the same steps to the same result, and the rule keeps RUN."""
    rs = _load("run_settings")
    opts = dict(rs.settings({"rtol": 1e-8, "atol": 1e-10, "max_step": 1e-3}, [1e-4]))["RUN rtol=0.0001"]
    assert opts["rtol"] == 1e-4 and opts["atol"] == pytest.approx(1e-6)
    rows = rs.main(["--models", "msl.first", "--repeat", "1", "--points", "201", "--rtols", "1e-4"])
    loose = next(r for r in rows if r["setting"] == "RUN rtol=0.0001")
    assert loose["steps"] == rows[0]["steps"] == 1001 and loose["err"] == rows[0]["err"]
    assert "msl.first              the rule chooses: RUN\n" in capsys.readouterr().out


def test_run_settings_rule():
    """The rule by hand: no larger errors, the reference's events, at least 5 % less CPU time; else RUN."""
    choice = _load("run_settings").choice
    row = lambda name, cpu, err=1e-6, traj=1e-5, dev=0.0: dict(setting=name, cpu=cpu, err=err, traj=traj,  # noqa: E731
                                                           event_dev=dev, steps=0)
    run = dict(row("RUN", 1.0), steps=100)                                  # (the others take 0 steps)
    assert choice([run, row("a", 0.96)])["setting"] == "RUN"                  # within the 5 % margin
    assert choice([run, row("a", 0.9), row("b", 0.8)])["setting"] == "b"
    assert choice([run, row("a", 0.5, err=2e-6)])["setting"] == "RUN"         # larger end-state error
    assert choice([run, row("a", 0.5, traj=2e-5)])["setting"] == "RUN"        # larger trajectory error
    assert choice([run, row("a", 0.5, dev=None)])["setting"] == "RUN"         # other events
    assert choice([run, row("a", 0.5, dev=1e-6)])["setting"] == "RUN"         # events moved by 1 us
    assert choice([dict(run, event_dev=2e-6), row("a", 0.5, dev=1e-6)])["setting"] == "a"   # less than RUN's
    assert choice([run, row("a", 0.5, err=1e-7, traj=1e-6), row("b", 0.4, traj=3e-5)])["setting"] == "a"
    same = dict(row("RUN rtol=0.001", 0.5), steps=100)
    assert choice([dict(run, steps=100), same])["setting"] == "RUN"     # RUN's steps and errors: the same result
    assert choice([dict(run, steps=100), dict(same, setting="BDF max_step=inf")])["setting"] == "RUN"
    assert choice([dict(run, steps=100), dict(same, steps=90)])["setting"] == "RUN rtol=0.001"


def test_event_overhead_instants_on_b4(capsys):
    """B4 has no relation and no time event inside (0, 1): its 7 event instants (as in the phase split above)
    are all crossings of the clutch's mode guards."""
    _load("event_overhead").main(["--instants", "--models", "b4"])
    line = capsys.readouterr().out.splitlines()[-1]
    counts = dict(item.rsplit(" ", 1) for item in line.split(None, 1)[1].split(", "))
    counts = {k: int(v) for k, v in counts.items()}
    assert counts["instants"] == 7 and counts["mode guard"] == 7
    assert counts["time events"] == counts["relation (no mode change)"] == counts["relation (mode change)"] == 0
    assert counts["relations"] == 0 and counts["hybrid components"] == 1


def test_step_bounds_script_on_msl_first(capsys):
    """msl.first: RUN's max_step sets its steps; the oscillation the script lists is the one of the hand-built
    two-inertia system (motor and gear reflected: 0.1 * 10**2 + 2 kg m**2 on the damper d = 10 to ground,
    spring c = 1e4 to the 2 kg m**2 load), from the companion matrix of M s**2 + C s + K."""
    import numpy as np

    import acausal as ac
    from acausal.models.msl import first

    sb = _load("step_bounds")
    assert sb.main(["--models", "msl.first"]) == 0
    out = capsys.readouterr().out
    assert "msl.first: RK45, rtol 1e-08, max_step 0.001: 1001 steps" in out
    assert "100 % of RUN's steps are max_step long" in out
    M, C = np.diag([12.0, 2.0]), np.diag([10.0, 0.0])
    K = 1e4 * np.array([[1.0, -1.0], [-1.0, 1.0]])
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
    lam = max(np.linalg.eigvals(A), key=lambda v: v.imag)
    cm = ac.compile_model(first.model())
    res = ac.simulate(cm, 1.0, **{k: v for k, v in first.RUN.items() if k not in ("t_end", "plot")})
    modes = sb.modes_at(cm, res, 0.5)
    osc = [m for m in modes if m[1] > 0]
    assert len(osc) == 1
    assert osc[0][0] == pytest.approx(lam, rel=1e-9)
    assert osc[0][2] == pytest.approx(-lam.real / abs(lam), rel=1e-9)


def test_rtf_budget_script_on_a_bdf_toggling_model(capsys):
    """rtf_budget.py splits a run whose kernel calls toggle relations and pass time stops (the BDF toggling
    kernel): the kernels' share is found (it once failed on such calls and found no kernel call for BDF)."""
    _load("rtf_budget").main(["--models", "synchroniser_actuation", "--repeat", "1"])
    out = capsys.readouterr().out
    line = next(ln for ln in out.splitlines() if ln.startswith("synchroniser_actuation"))
    assert "BDF" in line and "no kernel segment ran" not in line
    kernels = float(line.split("(kernels")[1].split(",")[0])
    wall = float(line.split("wall")[1].split("ms")[0])
    assert 0.0 < kernels < wall
    assert "real-time factor: now" in out
