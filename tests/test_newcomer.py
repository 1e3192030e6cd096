"""What a new user hit in the first hour, one test per problem (each fails on the code that had it).

(a) a config's ``import`` of a module beside it needed an undocumented PYTHONPATH;
(b) an imported detector without ``task_kinds`` failed mid-run on a depth task;
(c) ``lazy(..., "random_state")`` of a class without that argument crashed after 7 of 32 jobs;
(d) the leaderboard header named a hash that matches no folder and never the dataset's SNR / speeds;
(e) the read-only error of ``gearbench run`` advised a ``--root`` that command does not have;
(f) ``gearbench policy --help`` failed without gymnasium;
(g) ``policy eval --docs docs/policies`` overwrote tracked files;
(h) config errors carried pydantic leftovers and no did-you-mean;
(i) a normal run printed INFO lines into the progress bar (``tests/test_cli.py::
    test_a_normal_run_is_quiet_and_minus_v_shows_progress_messages`` and the substep test below);
(j) the printed block named the dataset by a content digest that differs between machines, and the
    ``random`` baseline hashed signal bytes;
(k) ``.ci/run`` did not run ruff.
"""

from __future__ import annotations

import sys
import textwrap
from pathlib import Path

import pytest

from gearbench.bench import runner
from gearbench.bench.config import load_config
from tests.test_faults_bench import TINY_RUN as FAULTS_TINY_RUN

ROOT = Path(__file__).resolve().parents[1]
QUICK = (ROOT / "gearbench" / "configs" / "quick.toml").read_text()


def _config(folder: Path, models: str, tasks=("detect",)) -> Path:
    """A quick.toml variant in ``folder`` with its own results and datasets folders and ``models``."""
    head = QUICK[:QUICK.index("[[tasks]]")]
    head = head.replace('results = "results/quick"', f'results = "{folder / "res"}"')
    head = head.replace('datasets_root = "datasets"', f'datasets_root = "{folder / "ds"}"')
    body = "".join(f'[[tasks]]\nname = "{t}"\ndataset = "quick"\n\n' for t in tasks)
    path = folder / "bench.toml"
    path.write_text(head + body + models)
    return path


@pytest.fixture
def own_module(tmp_path, monkeypatch):
    """Write a module beside the config; ``sys.path`` and ``sys.modules`` restored afterwards."""
    monkeypatch.setattr(sys, "path", list(sys.path))
    names = []

    def write(name: str, code: str) -> str:
        (tmp_path / f"{name}.py").write_text(textwrap.dedent(code))
        names.append(name)
        return name

    yield write
    for n in names:
        sys.modules.pop(n, None)


DETECTOR = """
    import numpy as np
    from sklearn.base import BaseEstimator, ClassifierMixin


    class Detector(ClassifierMixin, BaseEstimator):
        def fit(self, X, y):
            self.classes_ = np.unique(y)
            return self

        def decision_function(self, X):
            return np.asarray(X)[:, 0]
    """


def test_a_import_finds_a_module_beside_the_config_without_pythonpath(tmp_path, own_module):
    mod = own_module("nc_beside_a", DETECTOR)
    cfg = _config(tmp_path, f'[[models]]\nname = "mine"\nimport = "{mod}:Detector"\n')
    entry = load_config(cfg, allow_import=True).models[0]
    assert entry.import_ == f"{mod}:Detector"
    assert str(tmp_path) in sys.path
    with pytest.raises(ValueError, match=r"not part of gearbench.*--allow-import"):  # still refused without it
        load_config(_config(tmp_path, '[[models]]\nname = "other"\nimport = "nc_beside_b:Detector"\n'))
    with pytest.raises(ValueError, match=r"no module named 'nc_nowhere'.*put nc_nowhere\.py beside the config"):
        load_config(_config(tmp_path, '[[models]]\nname = "x"\nimport = "nc_nowhere:Detector"\n'), allow_import=True)


def test_b_a_detector_on_a_depth_task_is_refused_before_any_job(tmp_path, own_module):
    mod = own_module("nc_kinds_b", DETECTOR)
    cfg = _config(tmp_path, f'[[models]]\nname = "mine"\nimport = "{mod}:Detector"\n', tasks=("detect", "depth"))
    with pytest.raises(ValueError, match="nothing was run") as exc:
        runner.run(cfg, progress=False, allow_import=True)
    line = str(exc.value)
    assert "\n" not in line
    assert "models[0] ('mine') on task 'depth'" in line
    assert "without predict" in line
    assert "task_kinds" in line
    assert not (tmp_path / "ds").exists()  # no dataset built, no job run
    assert not (tmp_path / "res").exists()
    # declared: served on its detection task only, the depth task is skipped
    (tmp_path / f"{mod}.py").write_text(textwrap.dedent(DETECTOR) + '    task_kinds = ("detect",)\n')
    sys.modules.pop(mod, None)
    runner.preflight(load_config(cfg, allow_import=True))


def test_c_lazy_seed_param_of_a_class_without_it_is_refused_before_any_job(tmp_path, own_module):
    mod = own_module("nc_lazy_c", DETECTOR + """
    from gearbench.bench.models import lazy, register

    register("nc_lazy_c", ("detect",), lazy(__name__, "Detector", "random_state"))
    """)
    sys.path.append(str(tmp_path))  # (a plug-in package would be installed)
    __import__(mod)
    cfg = _config(tmp_path, '[[models]]\nname = "nc_lazy_c"\n', tasks=("detect", "early", "shift_speed"))
    with pytest.raises(ValueError, match="nothing was run") as exc:
        runner.run(cfg, progress=False)
    line = str(exc.value)
    assert "\n" not in line
    assert "models[0] ('nc_lazy_c') on task 'detect'" in line
    assert "Detector takes no argument 'random_state'" in line
    assert "nothing was run" in line
    assert not (tmp_path / "ds").exists()


def test_h_config_errors_are_one_line_with_the_key_value_range_and_did_you_mean(tmp_path):
    cases = {
        ("draws = 2", "draw = 2"): "datasets.quick.draw is not a known key; did you mean 'draws'?",
        ("n_boot = 1000", "n_bot = 1000"): "benchmark.n_bot is not a known key; did you mean 'n_boot'?",
        ("units = 24", "units = -3"): "datasets.quick.units = -3 is outside the allowed range [3, 1000]",
        ("units = 24", 'units = "x"'): "datasets.quick.units = 'x' must be an integer",
        ("seeds = [0]", "seeds = [0.5]"): "benchmark.seeds[0] = 0.5 must be an integer",
        ('preset = "A"', 'preset = "Z"'): "datasets.quick.preset = 'Z' is not one of ['A', 'B']",
        ('name = "logreg"', 'name = "logrge"'): "did you mean 'logreg'?",
        ('name = "early"', 'name = "erly"'): "tasks[1].name: task = 'erly' is not one of",
    }
    for (old, new), expected in cases.items():
        p = tmp_path / "c.toml"
        assert old in QUICK
        p.write_text(QUICK.replace(old, new, 1))
        with pytest.raises(ValueError, match=r"c\.toml: ") as exc:
            load_config(p)
        line = str(exc.value)
        assert expected in line, line
        assert "\n" not in line
        for leftover in ("Input should", "Value error", ": :", "(got", "Extra inputs"):
            assert leftover not in line, line
    assert "did you mean 'early'?" in line


#: the tiny run of the benchmark fault tests, with its folders under ``{folder}`` and the chance detector
TINY_RUN = FAULTS_TINY_RUN.format(name="nc", seeds="[0]", results="{folder}/res", root="{folder}/ds",
                                  models='[[models]]\nname = "random"\n')


def test_d_j_the_leaderboard_names_the_dataset_folder_and_its_conditions(tmp_path, capsys):
    """The header's dataset key is the folder the dataset lies in (named by its spec, the same on every
    machine), and the printed block says the dataset's speeds, loads and SNR; no content digest."""
    from gearbench.cli import main

    cfg = tmp_path / "nc.toml"
    cfg.write_text(TINY_RUN.format(folder=tmp_path))
    assert main(["run", str(cfg), "--workers", "1"]) == 0
    out = capsys.readouterr().out
    (folder,) = [p.name for p in (tmp_path / "ds").iterdir() if p.is_dir() and not p.name.startswith(".")]
    spec = load_config(cfg).datasets["tiny"]
    assert folder == spec.folder_name == f"tiny-{spec.content_hash()[:12]}"
    assert f"== detect: auroc (task v2, dataset {folder}; " in out
    assert (f"dataset {folder}: preset A; ideal tier; 4 units; uniform; speeds 2400 rpm; loads 60 N·m; "
            "SNR 20 dB") in out
    from gearbench.datasets import Dataset

    assert Dataset.open(tmp_path / "ds" / folder).digest[:12] not in out
    md = (tmp_path / "res" / "leaderboard.md").read_text()
    assert f"dataset {folder}; " in md
    assert "SNR 20 dB" in md
    assert main(["leaderboard", str(tmp_path / "res")]) == 0  # the stored manifest says the same
    assert f"dataset {folder}: preset A" in capsys.readouterr().out


def test_j_random_baseline_scores_follow_the_recording_number_not_the_signal_bits():
    """Feature values differ between machines in their last bits; the ``random`` baseline's scores must not."""
    import numpy as np
    import pandas as pd

    from baselines.chance import RandomDetector

    rng = np.random.default_rng(0)
    X = pd.DataFrame(rng.normal(size=(6, 3)), index=[10, 11, 12, 13, 14, 15], columns=["a", "b", "c"])
    y = np.array([0, 1, 0, 1, 0, 1])
    det = RandomDetector(random_state=3).fit(X, y)
    s = det.decision_function(X)
    other_machine = X * (1 + 4 * np.finfo(float).eps)  # the last bits differ
    assert not np.array_equal(other_machine.to_numpy(), X.to_numpy())
    np.testing.assert_array_equal(det.decision_function(other_machine), s)
    shuffled = X.iloc[::-1]
    np.testing.assert_array_equal(det.decision_function(shuffled), s[::-1])  # a row's score is its own
    assert not np.array_equal(RandomDetector(random_state=4).fit(X, y).decision_function(X), s)


def test_e_read_only_advice_names_what_the_command_has(tmp_path, read_only_tree, cli_obeying_file_modes):
    """``gearbench run`` has no ``--root``: its advice names the config's ``benchmark.datasets_root``;
    ``gearbench dataset build`` keeps advising its ``--root``."""
    cfg = tmp_path / "nc.toml"
    cfg.write_text(TINY_RUN.format(folder=tmp_path))
    (tmp_path / "ds").mkdir()
    read_only_tree(tmp_path / "ds")
    spec = tmp_path / "spec.toml"
    table = TINY_RUN[TINY_RUN.index("[datasets.tiny]"):TINY_RUN.index("[[tasks]]")]
    spec.write_text(table.replace("[datasets.tiny]", '[dataset]\nname = "tiny"'))
    (run, build) = cli_obeying_file_modes(["run", str(cfg)], ["dataset", "build", str(spec), "--root",
                                                              str(tmp_path / "ds")])
    assert run[0] != 0
    assert len(run[1]) == 1, run
    assert "read-only: choose a writable benchmark.datasets_root in the config" in run[1][0]
    assert "--root" not in run[1][0]
    assert build[0] != 0
    assert "read-only: choose a writable --root" in build[1][0]


def _without_gymnasium(*argv):
    import subprocess

    code = ("import sys; sys.modules['gymnasium'] = None\nfrom gearbench.cli import main\n"
            f"sys.exit(main({list(argv)!r}))")
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                          env={**__import__("os").environ, "PYTHONPATH": str(ROOT)})


def test_f_policy_help_works_without_gymnasium():
    r = _without_gymnasium("policy", "--help")
    assert r.returncode == 0, r.stderr
    text = " ".join(r.stdout.split())
    assert "usage: gearbench policy" in text
    assert "needs the optional package 'gymnasium'" in text
    assert "pip install 'gearbench[" in text
    r = _without_gymnasium("policy", "eval")
    assert r.returncode == 1
    assert r.stderr.strip().splitlines() == [
        "gearbench policy: error: needs the optional package 'gymnasium', which is not installed: "
        + r.stderr.strip().split("which is not installed: ")[1]]
    assert _without_gymnasium("--help").returncode == 0


def test_g_policy_eval_docs_refuses_to_overwrite_existing_pages(tmp_path, capsys):
    from gearbench.cli import main

    docs = tmp_path / "docs"
    docs.mkdir()
    (docs / "table.md").write_text("shipped table\n")
    rc = main(["policy", "eval", "--docs", str(docs), "--out", str(tmp_path / "out"), "--policies", "run_to_failure"])
    assert rc == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "--docs" in line
    assert "table.md" in line
    assert "--overwrite-docs" in line
    assert (docs / "table.md").read_text() == "shipped table\n"
    assert not (tmp_path / "out").exists()  # refused before any work


def test_i_substep_adaptation_is_quiet_by_default_and_shown_with_minus_v(caplog):
    """The refinement of the step (INFO of gearbench.dynamics.simulate, 48 lines in a quick run) is not
    shown under the command's default level; ``-v`` shows it.  The dataset build is covered by
    ``tests/test_cli.py::test_a_normal_run_is_quiet_and_minus_v_shows_progress_messages``."""
    import logging

    import gearbench as gb
    from gearbench.cli import main
    from gearbench.crack import paper2_cases

    st = gb.SimulationSettings(revolutions=1.2, drop_revolutions=0.2, fs=50e3, rtol=1e-7)
    case = paper2_cases("depth_and_length")[19]
    lines = {}
    root, top = logging.getLogger("gearbench"), logging.getLogger()
    level, top_level = root.level, top.level
    top.setLevel(logging.DEBUG)  # a host that lets everything through: the command alone must quieten it
    try:
        for flags in ([], ["-v"]):
            assert main([*flags, "simulate", "--cases", "0"]) == 2  # a refused command sets the level too
            caplog.clear()
            gb.simulate(gb.presets.get("A"), case, st)
            lines[tuple(flags)] = [r.getMessage() for r in caplog.records if "substeps" in r.getMessage()]
    finally:
        root.setLevel(level)
        top.setLevel(top_level)
    assert lines[()] == []
    assert lines[("-v",)]
    assert "substeps" in lines[("-v",)][0]


def test_k_ci_runs_ruff_and_the_docs_build():
    steps = [line.strip() for line in (ROOT / ".ci" / "run").read_text().splitlines()
             if line.strip() and not line.lstrip().startswith("#")]
    assert "ruff check ." in steps
    assert any(s.startswith("mkdocs build --strict") for s in steps)
    assert steps.index("ruff check .") < steps.index("python -m pytest")  # the fast check first
