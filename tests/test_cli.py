"""The ``gearbench`` command: start-up, version, errors a person can act on, Ctrl-C, and the commands
end to end (stiffness table and figures, reproduce, a tiny benchmark run, the leaderboard).

Faults are real: a folder made read-only (``chattr +i`` when running as root, else ``chmod``), a real
SIGINT to a running process, a package made unimportable in a child interpreter.
"""

from __future__ import annotations

import ast
import csv
import json
import os
import re
import resource
import shutil
import signal
import subprocess
import sys
import threading
import tomllib
from pathlib import Path

import numpy as np
import pytest

from gearbench.cli import COMMANDS, main
from gearbench.stiffness import FINE_GRID
from tests.test_faults_bench import TINY_RUN as FAULTS_TINY_RUN

ROOT = Path(__file__).resolve().parents[1]
#: third-party packages that take tenths of seconds to import: `gearbench --help` loads none
HEAVY = ("numpy", "scipy", "numba", "sklearn", "pandas", "matplotlib", "torch", "gymnasium", "zarr", "pyarrow",
         "dask", "pydantic", "tqdm")


def gearbench(*args, timeout=120, **kw) -> subprocess.CompletedProcess:
    """``python -m gearbench ARGS`` in a child process, on this checkout."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "gearbench", *args], capture_output=True, text=True,
                          timeout=timeout, env=env, cwd=kw.pop("cwd", ROOT), **kw)


def python(code: str, timeout=120) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=timeout,
                          env=env, cwd=ROOT)


def error_line(stderr: str) -> str:
    """The one line an error is reported in (fails if there is more, e.g. a traceback)."""
    lines = [x for x in stderr.splitlines() if x.strip()]
    assert len(lines) == 1, f"expected one line, got:\n{stderr}"
    return lines[0]


# ------------------------------------------------------------------------------------ the command


def test_help_lists_every_command_and_loads_no_numerical_library():
    r = python("import sys\nfrom gearbench.cli import main\ntry:\n    main(['--help'])\nexcept SystemExit as e:\n"
               "    code = e.code\nprint('MODULES', sorted({m.split('.')[0] for m in sys.modules}), code)")
    assert r.returncode == 0, r.stderr
    line = next(x for x in r.stdout.splitlines() if x.startswith("MODULES"))
    loaded = set(ast.literal_eval(line[len("MODULES "):line.rindex("]") + 1]))
    assert not loaded & set(HEAVY), f"gearbench --help imported {sorted(loaded & set(HEAVY))}"
    assert line.endswith(" 0")
    for name, (_, help_) in COMMANDS.items():
        assert re.search(rf"^\s+{name}\s+{re.escape(help_)}$", r.stdout, re.M), name
    assert "exit status:" in r.stdout
    assert "130 interrupted" in r.stdout


def test_help_is_fast():
    """`gearbench --help` takes under 0.5 s: the CPU time of the whole process, interpreter start included
    (CPU time, not wall time, so that other work on a shared machine does not decide; best of three)."""
    best = float("inf")
    for _ in range(3):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        r = gearbench("--help")
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        best = min(best, after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
        assert r.returncode == 0
        assert "usage: gearbench" in r.stdout
    assert best < 0.5, f"gearbench --help took {best:.2f} s of CPU time"


def test_version_is_the_project_version():
    version = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
    r = gearbench("--version")
    assert r.returncode == 0
    assert r.stdout.strip() == f"gearbench {version}"


def test_import_gearbench_is_light_and_subsystems_are_attributes():
    r = python("import sys, gearbench\nbefore = sorted({m.split('.')[0] for m in sys.modules})\n"
               "subs = ['features', 'signals', 'dynamics', 'datasets', 'bench', 'envs']\n"
               "mods = [getattr(gearbench, s).__name__ for s in subs]\n"
               "print(before)\nprint(mods)\nprint(gearbench.features.rms is __import__('gearbench.features', "
               "fromlist=['rms']).rms, gearbench.Crack.__module__, gearbench.SimulationSettings().fs)\n"
               "print(hasattr(gearbench, 'no_such_thing'))")
    assert r.returncode == 0, r.stderr
    before, mods, same, exists = r.stdout.splitlines()
    assert not set(ast.literal_eval(before)) & set(HEAVY)
    assert ast.literal_eval(mods) == [f"gearbench.{s}" for s in
                                      ("features", "signals", "dynamics", "datasets", "bench", "envs")]
    assert same == "True gearbench.crack 200000.0"
    assert exists == "False"


def test_command_modules_import_only_the_standard_library_at_module_level():
    """What `gearbench COMMAND` imports before the command runs: its cli module's top-level imports must be
    the standard library (or gearbench modules that are themselves standard-library only)."""
    def heavy_imports(path: Path, seen: set) -> list[str]:
        tree = ast.parse(path.read_text())
        pkg = path.relative_to(ROOT).with_suffix("").parts[:-1] if path.name != "__init__.py" else \
            path.relative_to(ROOT).parts[:-1]
        out = []
        for node in tree.body:
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module != "__future__":
                base = list(pkg[:len(pkg) - node.level + 1]) if node.level else []
                names = [".".join(base + ([node.module] if node.module else []))]
            for n in names:
                top = n.split(".")[0]
                if top in sys.stdlib_module_names:
                    continue
                target = ROOT.joinpath(*n.split("."))
                target = target / "__init__.py" if target.is_dir() else target.with_suffix(".py")
                if top == "gearbench" and target.exists():
                    if target not in seen:
                        seen.add(target)
                        out += [f"{n} -> {x}" for x in heavy_imports(target, seen)]
                else:
                    out.append(n)
        return out

    modules = {m for m, _ in COMMANDS.values()} | {"gearbench.cli", "gearbench.__main__"}
    bad = {}
    for m in sorted(modules):
        path = ROOT.joinpath(*m.split(".")).with_suffix(".py")
        found = heavy_imports(path, set())
        if found:
            bad[m] = found
    # other branches of this round make these light (reported to the lead); the set can only shrink
    known = {"gearbench.stiffness.cli", "gearbench.dynamics.cli"}
    assert set(bad) <= known, {m: bad[m] for m in set(bad) - known}
    assert set(bad) == known, f"now standard-library only, remove from known: {sorted(known - set(bad))}"


def test_every_command_is_registered_by_its_module():
    """The command table names, for each command, the module whose register() defines it."""
    import argparse
    import importlib
    by_module: dict[str, set] = {}
    for name, (module, _) in COMMANDS.items():
        by_module.setdefault(module, set()).add(name)
    for module, names in by_module.items():
        sub = argparse.ArgumentParser().add_subparsers()
        importlib.import_module(module).register(sub)
        assert set(sub.choices) == names, module


def test_python_dash_m_runs_a_command():
    """`python -m gearbench modal` prints the eigenfrequencies the library computes."""
    from gearbench import presets
    from gearbench.dynamics import modes
    r = gearbench("modal", "--preset", "A", "--km", "3.55e8")
    assert r.returncode == 0, r.stderr
    printed = [float(x) for x in re.search(r"eigenfrequencies \(Hz\) ([\d., ]+);", r.stdout).group(1).split(",")]
    expected = [f for f in modes(presets.get("A"), "6dof", 3.55e8).frequencies if f > 0]
    assert np.allclose(printed, expected, atol=0.05)


def test_unknown_command_is_refused():
    r = gearbench("simulat")
    assert r.returncode == 2
    assert "invalid choice: 'simulat'" in r.stderr


def test_missing_optional_package_names_the_extra():
    """A command whose optional dependency is missing stays listed and says which extra to install."""
    code = ("import sys\nsys.modules['gymnasium'] = None      # `import gymnasium` now fails for real\n"
            "from gearbench.cli import main\nrc = main(['policy', 'eval', '--episodes', '1'])\n"
            "print('RC', rc)\ntry:\n    main(['--help'])\nexcept SystemExit:\n    pass\n")
    r = python(code)
    assert "RC 1" in r.stdout, r.stdout + r.stderr
    assert error_line(r.stderr) == ("gearbench policy: error: needs the optional package 'gymnasium', which is "
                                    "not installed: pip install 'gearbench[env]'")
    assert re.search(r"^\s+policy\s+maintenance policies", r.stdout, re.M)


# ------------------------------------------------------------------------------- errors and Ctrl-C


def test_library_errors_are_one_line_and_traceback_on_request(capsys):
    assert main(["simulate", "--cases", "0"]) == 2
    line = error_line(capsys.readouterr().err)
    assert line.startswith("gearbench simulate: error: ")
    assert "outside the allowed range" in line
    assert main(["--traceback", "simulate", "--cases", "0"]) == 2
    err = capsys.readouterr().err
    assert "Traceback (most recent call last)" in err
    assert "ValueError" in err
    assert err.strip().splitlines()[-1] == line
    assert main(["simulate", "--cases", "0", "--traceback"]) == 2        # accepted after the command too
    assert "Traceback" in capsys.readouterr().err


def test_verbose_shows_debug_messages():
    quiet = gearbench("reproduce", "paper2", "--seed", "-1")
    loud = gearbench("-vv", "reproduce", "paper2", "--seed", "-1")
    assert quiet.returncode == loud.returncode == 2
    assert "argument --seed: -1 is outside the allowed range [0, inf)" in quiet.stderr
    assert "DEBUG" not in quiet.stderr
    assert "DEBUG gearbench.cli: commands ['reproduce'] from gearbench.reproduce.cli" in loud.stderr


def test_a_normal_run_is_quiet_and_minus_v_shows_progress_messages(tmp_path):
    """By default a command prints no INFO line (they used to flood the progress bar); -v shows them."""
    spec = tmp_path / "tiny.toml"
    spec.write_text('[dataset]\nname = "tiny"\npreset = "A"\nscenarios = ["uniform"]\ndepths_mm = [0.0, 1.2]\n'
                    'speeds_rpm = [2400.0]\nloads_nm = [60.0]\nsnr_db = [20.0]\ndraws = 1\nunits = 3\n'
                    'revolutions = 1\nfs = 40000.0\npoints_per_mesh = 20\nn_slices = 4\n')
    quiet = gearbench("dataset", "build", str(spec), "--root", str(tmp_path / "a"), timeout=300)
    assert quiet.returncode == 0, quiet.stderr
    assert "INFO" not in quiet.stderr
    loud = gearbench("-v", "dataset", "build", str(spec), "--root", str(tmp_path / "b"), timeout=300)
    assert loud.returncode == 0, loud.stderr
    assert "INFO gearbench.datasets" in loud.stderr
    assert "DEBUG" not in loud.stderr


@pytest.fixture
def read_only_dir(tmp_path):
    """A folder nobody can write into: ``chattr +i`` as root (root ignores permission bits), else chmod."""
    d = tmp_path / "ro"
    d.mkdir()
    root = os.geteuid() == 0
    if root:
        if shutil.which("chattr") is None or subprocess.run(["chattr", "+i", str(d)]).returncode != 0:
            pytest.skip("running as root without chattr: cannot make a read-only folder")
    else:
        d.chmod(0o555)
    try:
        (d / "probe").write_text("x")
    except OSError:
        pass
    else:
        pytest.skip("the folder stayed writable")
    yield d
    if root:
        subprocess.run(["chattr", "-i", str(d)], check=True)
    else:
        d.chmod(0o755)


def test_os_errors_are_one_line_naming_the_path(tmp_path, read_only_dir, capsys):
    # a missing input file
    assert main(["run", str(tmp_path / "missing.toml")]) != 0
    assert str(tmp_path / "missing.toml") in error_line(capsys.readouterr().err)
    # a folder given where a file is expected, as input and as output
    assert main(["run", str(tmp_path)]) != 0
    assert str(tmp_path) in error_line(capsys.readouterr().err)
    (tmp_path / "plot.png").mkdir()
    assert main(["modal", "--km", "3.55e8", "--plot", str(tmp_path / "plot.png")]) == 1
    plot = str(tmp_path / "plot.png")
    assert error_line(capsys.readouterr().err) == f"gearbench modal: error: cannot write {plot!r}: Is a directory"
    # an output into a read-only folder
    assert main(["modal", "--km", "3.55e8", "--plot", str(read_only_dir / "frf.png")]) == 1
    line = error_line(capsys.readouterr().err)
    assert line.startswith("gearbench modal: error: cannot write into folder ")
    assert str(read_only_dir) in line
    assert not list(read_only_dir.iterdir())
    # an output whose parent is a file
    (tmp_path / "file.txt").write_text("x")
    assert main(["modal", "--km", "3.55e8", "--plot", str(tmp_path / "file.txt" / "frf.png")]) == 1
    assert str(tmp_path / "file.txt") in error_line(capsys.readouterr().err)
    # an output folder given as a file
    assert main(["reproduce", "paper3", "--out", str(tmp_path / "file.txt")]) == 1
    assert error_line(capsys.readouterr().err) == (f"gearbench reproduce: error: --out is not a folder: "
                                                   f"{str(tmp_path / 'file.txt')!r}")


def test_missing_parents_of_an_output_are_created(tmp_path, capsys):
    out = tmp_path / "a" / "b" / "frf.png"
    assert main(["modal", "--km", "3.55e8", "--plot", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def _read_until(stream, pattern: str, timeout: float) -> list[str]:
    """Lines of ``stream`` up to the first matching ``pattern`` (regex); fails after ``timeout`` s or at its end.

    Read in a thread, so the deadline holds while a line is awaited; the stream is left for the caller after it.
    """
    lines, found = [], threading.Event()

    def read():
        for line in stream:
            lines.append(line)
            if re.search(pattern, line):
                found.set()
                return

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    reader.join(timeout)
    assert found.is_set(), f"no line matching {pattern!r} in {timeout} s; got:\n{''.join(lines)}"
    return lines


def test_ctrl_c_stops_with_a_short_message_and_130(tmp_path):
    """SIGINT once the study is simulating (its first debug line "simulated N cases", after every import,
    seconds before the end): exit 130, one line, nothing half-written."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    # a test run started in the background (``pytest &``) inherits SIGINT ignored, and a Python started
    # with SIGINT ignored keeps ignoring it: the child gets the default disposition back
    p = subprocess.Popen([sys.executable, "-m", "gearbench", "-vv", "reproduce", "paper2", "--out", str(tmp_path)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=ROOT,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        _read_until(p.stderr, r"DEBUG gearbench\.dynamics\.simulate: simulated \d+ cases", timeout=300)
        assert p.poll() is None, "the study ended before it could be interrupted"
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=120)
    finally:
        if p.poll() is None:
            p.kill()
            p.communicate()
    assert p.returncode == 130, err
    assert out.startswith("reproduce paper2:"), out       # started, never finished
    assert "files in" not in out, out
    assert error_line("\n".join(x for x in err.splitlines() if not x.startswith("DEBUG "))) == \
        "gearbench reproduce: interrupted"
    assert not [f for f in tmp_path.rglob("*") if ".tmp" in f.name]          # nothing half-written left


# ------------------------------------------------------------------------------ commands end to end


def test_stiffness_json_and_figures(tmp_path, capsys):
    """The table of `gearbench stiffness` is the library's mesh stiffness of the named cases."""
    from gearbench import mesh_stiffness, presets
    from gearbench.crack import paper2_cases
    assert main(["stiffness", "--preset", "A", "--scenario", "depth_and_length", "--cases", "1,20",
                 "--points-per-mesh", "20", "--json", "--plot", str(tmp_path / "km.png")]) == 0
    out = json.loads(capsys.readouterr().out)
    rows = {r["case"]: r for r in out["rows"]}
    system = presets.get("A")
    c20 = paper2_cases("depth_and_length")[19]
    ms = mesh_stiffness(system, [None, c20], FINE_GRID, points_per_mesh=20)
    win = ms.cracked_window()
    assert rows[1]["reduction_pct"] == 0.0
    assert rows[20]["reduction_pct"] == pytest.approx(100 * (1 - ms.km[1, win].min() / ms.km[0, win].min()),
                                                      rel=1e-12)
    assert rows[20]["q0_mm"] == pytest.approx(c20.depth * 1e3)
    assert (tmp_path / "km.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(["method3", "--plot", str(tmp_path / "m3.png")]) == 0
    assert (tmp_path / "m3.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(["stiffness", "--cases", "21"]) == 2
    assert "case 21 is outside the allowed range [1, 20]" in error_line(capsys.readouterr().err)


def test_reproduce_writes_tables_figures_and_summary(tmp_path, capsys):
    """`gearbench reproduce paper3` end to end: the CSV, the figures and the Markdown summary, whose
    numbers are those of the CSV."""
    assert main(["reproduce", "paper3", "--out", str(tmp_path)]) == 0
    assert re.search(rf"reproduce paper3: 5 files in {re.escape(str(tmp_path))} \(\d+\.\d s\)",
                     capsys.readouterr().out)
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "paper3.md", "paper3_fig13_methods.png", "paper3_indicators.csv", "paper3_km_ABCD.csv", "paper3_km_ABCD.png"]
    rows = list(csv.DictReader((tmp_path / "paper3_indicators.csv").read_text().splitlines()))
    assert [int(r["case"]) for r in rows] == list(range(1, 21))
    md = (tmp_path / "paper3.md").read_text()
    assert md.startswith("<!-- generated by `gearbench reproduce paper3`; simulator_version=")
    assert f"kurtosis {float(rows[-1]['m1_kurtosis']):.1f} vs {float(rows[-1]['m3_kurtosis']):.1f}" in md


#: the tiny run of the benchmark fault tests: the chance detector and a threshold on the residual kurtosis
TINY_RUN = FAULTS_TINY_RUN.format(name="tiny", seeds="[0]", results="{results}", root="{root}",
                                  models='[[models]]\nname = "random"\n'
                                         '[[models]]\nname = "threshold:residual_kurtosis"\n')


def test_run_and_leaderboard(tmp_path, capsys):
    """A tiny benchmark run: one record per model, and the leaderboard shows the AUROC of each record's
    own test predictions (recomputed here with scikit-learn)."""
    cfg = tmp_path / "tiny.toml"
    cfg.write_text(TINY_RUN.format(results=tmp_path / "res", root=tmp_path / "data"))
    assert main(["run", str(cfg)]) == 0
    out = capsys.readouterr().out
    assert "== detect: auroc" in out
    records = {json.loads(p.read_text())["model"]: json.loads(p.read_text())
               for p in (tmp_path / "res").rglob("seed0-*.json")}
    assert set(records) == {"random", "threshold:residual_kurtosis"}
    assert main(["leaderboard", str(tmp_path / "res"), "--out", str(tmp_path / "lb")]) == 0
    md = (tmp_path / "lb" / "leaderboard.md").read_text()
    assert capsys.readouterr().out.startswith(md.rstrip()[:40])
    for name, rec in records.items():  # between-gearbox AUROC: pairs of different units (one unit per fold
        t = rec["test"]                 # here, so across folds: the pooled variant)
        fold, y, s, unit = (np.asarray(t[k]) for k in ("fold", "target", "score", "unit"))
        assert all(np.unique(unit[fold == f]).size == 1 for f in np.unique(fold))
        good = n = 0.0
        for i in np.flatnonzero(y == 1):
            for j in np.flatnonzero((y == 0) & (unit != unit[i])):
                good += 1.0 if s[i] > s[j] else 0.5 if s[i] == s[j] else 0.0
                n += 1
        auroc = good / n
        assert re.search(rf"\| {re.escape(name)} \| [^|]+ \| {auroc:.3f} \[", md), (name, auroc)
    for name in ("leaderboard.md", "leaderboard.html", "leaderboard.png"):
        assert (tmp_path / "res" / name).stat().st_size > 0


def test_bad_config_is_refused_before_anything_is_written(tmp_path, capsys):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(TINY_RUN.format(results=tmp_path / "res", root=tmp_path / "data").replace("units = 4", "unitz = 4"))
    assert main(["run", str(cfg)]) == 2
    assert "unitz" in capsys.readouterr().err
    assert not (tmp_path / "res").exists()
    assert not (tmp_path / "data").exists()


def test_dataset_build_refuses_a_bad_spec(tmp_path, capsys):
    spec = tmp_path / "spec.toml"
    spec.write_text('[dataset]\nname = "x"\nscenarios = ["uniform"]\ndepths_mm = [0.0, 5.0]\n'
                    'speeds_rpm = [2400.0]\nloads_nm = [60.0]\nsnr_db = [20.0]\n')
    assert main(["dataset", "build", str(spec), "--root", str(tmp_path / "d")]) == 2
    assert "depth" in capsys.readouterr().err  # 5 mm is deeper than the tooth allows
    assert not (tmp_path / "d").exists()
    assert main(["dataset", "build", str(tmp_path / "missing.toml")]) != 0
    assert str(tmp_path / "missing.toml") in error_line(capsys.readouterr().err)


def test_simulate_and_stiffness_share_one_case_syntax_and_table(tmp_path, capsys):
    """`--cases` means the same for both commands: ranges, 'all', and the preset's own case series (set B:
    the Paper IV grid, case 13 = q0 1.2 mm, for both); backwards ranges and repeats are refused."""
    from gearbench.crack import case_series, parse_case_numbers
    from gearbench.presets import get

    assert parse_case_numbers("1-3,20", 20) == [1, 2, 3, 20]
    assert parse_case_numbers("all", 4) == [1, 2, 3, 4]
    for bad, why in (("20-1", "runs backwards"), ("1,1", "given twice"), ("x", "expected 1-based"), ("", "expected")):
        with pytest.raises(ValueError, match=why):
            parse_case_numbers(bad, 20)
    b13 = case_series("uniform", get("B"))[12]
    assert b13.depth == pytest.approx(1.2e-3)
    out = tmp_path / "b.npz"
    assert main(["simulate", "--preset", "B", "--scenario", "uniform", "--cases", "12-13", "--revs", "1.2",
                 "--fs", "50000", "--out", str(out)]) == 0
    sim = capsys.readouterr().out
    assert "case 13: " in sim
    assert "1.2" in sim.split("case 13: ")[1].split(";")[0]
    assert main(["stiffness", "--preset", "B", "--scenario", "uniform", "--cases", "13", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)["rows"]
    assert rows[0]["case"] == 13
    assert rows[0]["q0_mm"] == pytest.approx(1.2)
    assert main(["simulate", "--cases", "3-1"]) == 2
    assert "runs backwards" in error_line(capsys.readouterr().err)
    assert main(["simulate", "--revs", "1"]) == 2  # the user's option named, not an internal field
    err = error_line(capsys.readouterr().err)
    assert "--revs = 1" in err
    assert "drop_revolutions" not in err


def test_spectrum_plot_reaches_the_structural_modes():
    """The simulate spectrum plot runs past set A's 6.7 and 12.6 kHz modes by default, never past Nyquist,
    and refuses a non-positive limit."""
    from gearbench.dynamics.plots import spectrum_limit

    assert spectrum_limit(50e3) > 12.6e3
    assert spectrum_limit(20e3) == 10e3
    assert spectrum_limit(200e3, 30e3) == 30e3
    with pytest.raises(ValueError, match="fmax"):
        spectrum_limit(50e3, 0.0)


def test_every_option_of_every_command_explains_itself():
    """Each option of each (sub)command has a help text, and each command shows its defaults."""
    import argparse

    from gearbench.cli import build_parser

    missing, plain = [], []

    def walk(parser, path):
        for a in parser._actions:
            if isinstance(a, argparse._SubParsersAction):
                for name, sp in a.choices.items():
                    if not sp._subparsers and sp.formatter_class is argparse.HelpFormatter:
                        plain.append(f"{path} {name}")
                    walk(sp, f"{path} {name}")
            elif not isinstance(a, argparse._HelpAction) and not a.help:
                missing.append(f"{path} {a.option_strings or a.dest}")

    walk(build_parser(), "gearbench")
    assert not missing, f"options without help: {missing}"
    assert not plain, f"commands that do not show their defaults: {plain}"
