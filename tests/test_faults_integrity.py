"""Integrity faults: code that would run before a check, data loss, silent wrong results, unclear errors.

Every fault is real: a module whose import creates a marker file, an installed plug-in (a real
``.dist-info`` on ``sys.path``) that creates one, records and caches edited and re-digested with the
public functions, a user's own files in the results folder, a lock held by a live process."""

from __future__ import annotations

import json
import logging
import os
import socket
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from gearbench import presets
from gearbench.bench import cache, runner, tasks
from gearbench.bench import models as registry
from gearbench.bench.config import ModelEntry, load_config
from gearbench.cli import main
from tests.test_bench import _fake_meta, _FakeDataset, fake_features
from tests.test_faults_bench import TINY_RUN, _config

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def fake():
    meta = _fake_meta(8)
    return _FakeDataset(meta), fake_features(meta)


def _python(code: str, *paths, check=True) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO), *map(str, paths)])}
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=env,
                          check=check)


# -- code runs before a check ------------------------------------------------------------------------
SIDE_EFFECT = """
from pathlib import Path
Path({marker!r}).write_text("imported")

from sklearn.base import BaseEstimator, ClassifierMixin


class Model(ClassifierMixin, BaseEstimator):
    def fit(self, X, y):
        return self

    def decision_function(self, X):
        return X["f"].to_numpy()
"""


def test_a_config_import_with_a_side_effect_leaves_no_trace_unless_allowed(tmp_path, capsys):
    """Acceptance: the module's top-level code (which writes a marker) never runs unless the user allowed it."""
    marker = tmp_path / "marker"
    mod = tmp_path / "pkgs" / "sidefx_mod.py"
    mod.parent.mkdir()
    mod.write_text(SIDE_EFFECT.format(marker=str(marker)))
    cfg = _config(tmp_path, "fx", models='[[models]]\nname = "fx"\nimport = "sidefx_mod:Model"')
    load = "import sys\nfrom gearbench.bench.config import load_config\n"
    r = _python(load + "try:\n    load_config(sys.argv[1])\nexcept ValueError as e:\n    print(e)\n"
                .replace("sys.argv[1]", repr(str(cfg))), mod.parent)
    assert "nothing was imported" in r.stdout
    assert "--allow-import" in r.stdout
    assert not marker.exists()
    r = _python(f"import sys\nfrom gearbench.cli import main\nsys.exit(main(['run', {str(cfg)!r}]))", mod.parent,
                check=False)
    assert r.returncode == 2
    assert "sidefx_mod:Model" in r.stderr
    assert not marker.exists()
    assert not (tmp_path / "res").exists()
    # allowed: the module is imported (its code runs) and the model is accepted
    r = _python(load + f"cfg = load_config({str(cfg)!r}, allow_import=True)\nprint(cfg.models[0].import_)",
                mod.parent)
    assert "sidefx_mod:Model" in r.stdout
    assert marker.read_text() == "imported"


def test_an_import_of_a_module_that_is_not_installed_is_refused_without_importing(tmp_path):
    cfg = _config(tmp_path, "nx", models='[[models]]\nname = "nx"\nimport = "no_such_pkg_xyz.sub:Model"')
    with pytest.raises(ValueError, match=r"no module named 'no_such_pkg_xyz' is installed"):
        load_config(cfg, allow_import=True)
    assert "no_such_pkg_xyz" not in sys.modules


def _install_plugin(site: Path, marker: Path) -> None:
    """A real installed distribution with a ``gearbench.models`` entry point (a .dist-info on sys.path)."""
    dist = site / "fakeplug-1.0.dist-info"
    dist.mkdir(parents=True)
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: fakeplug\nVersion: 1.0\n")
    (dist / "entry_points.txt").write_text("[gearbench.models]\nfakeplug_model = fakeplug_mod\n")
    (site / "fakeplug_mod.py").write_text(textwrap.dedent(f"""
        from pathlib import Path
        Path({str(marker)!r}).write_text("imported")
        from gearbench.bench.models import lazy, register
        register("fakeplug_model", ("detect",), lazy("baselines.chance", "RandomDetector", "random_state"))
    """))


def test_an_installed_plugin_is_imported_only_when_a_config_names_its_model(tmp_path):
    """Acceptance: a config naming only built-in models leaves the plug-in unimported."""
    marker = tmp_path / "plugin-imported"
    _install_plugin(tmp_path / "site", marker)
    builtin = _config(tmp_path, "b", models='[[models]]\nname = "random"\n[[models]]\nname = "threshold:f"')
    named = _config(tmp_path, "p", models='[[models]]\nname = "fakeplug_model"')
    code = ("import sys\nfrom importlib.metadata import entry_points\nfrom gearbench.bench.config import load_config\n"
            "assert any(e.name == 'fakeplug_model' for e in entry_points(group='gearbench.models'))\n"
            "load_config(sys.argv[1])\nprint('fakeplug_mod' in sys.modules)\n")
    r = _python(code.replace("sys.argv[1]", repr(str(builtin))), tmp_path / "site")
    assert r.stdout.strip() == "False"
    assert not marker.exists()
    r = _python(code.replace("sys.argv[1]", repr(str(named))), tmp_path / "site")
    assert r.stdout.strip() == "True"
    assert marker.exists()


def test_a_plugin_cannot_register_a_builtin_name_again():
    registry.resolve("random")  # the baselines are registered
    with pytest.raises(ValueError, match=r"'random' is already registered by 'baselines.registry'"):
        registry.register("random", ("detect",), lambda p, seed: None)
    assert registry.implementation(registry._REGISTRY["random"])["module"] == "baselines.chance"


def test_the_record_key_follows_the_implementation(fake, tmp_path, monkeypatch):
    """Another implementation under one name (an edited model file) gets another key; nothing is reused."""
    ds, feats = fake
    mod = tmp_path / "impl_mod.py"
    mod.write_text(SIDE_EFFECT.format(marker=str(tmp_path / "m")))
    monkeypatch.syspath_prepend(str(tmp_path))
    entry = ModelEntry(name="impl", **{"import": "impl_mod:Model"})
    task = tasks.get("detect")
    a = runner.run_one(task, ds, feats, entry, 0, tmp_path / "res")
    assert a["key_fields"]["implementation"]["qualname"] == "Model"
    assert a["key_fields"]["implementation"]["module"] == "impl_mod"
    mod.write_text(mod.read_text().replace('X["f"]', 'X["g"]'))
    b = runner.run_one(task, ds, feats, entry, 0, tmp_path / "res")
    assert b["key"] != a["key"]
    assert not b.get("reused")
    # and a registered name: the key carries the module and class the factory builds
    r1 = registry.resolve("random").implementation
    assert r1["module"] == "baselines.chance"
    assert r1["qualname"] == "RandomDetector"
    assert len(r1["source_sha256"]) == 64


# -- tamper evidence -------------------------------------------------------------------------------------
def test_a_feature_cache_edited_and_redigested_is_rebuilt(tmp_path, caplog):
    """A column set to the label, the stored SHA-256 recomputed with the module's own digest: refused."""
    root = tmp_path / "datasets"
    path = root / "ds" / "features-x.parquet"
    key = {"kind": "features", "dataset_digest": "d"}
    rng = np.random.default_rng(0)
    label = np.repeat([0.0, 1.0], 20)
    df = pd.DataFrame({"f": rng.normal(size=40), "label": label})
    cache.write_table(path, key, df)
    assert cache.read_table(path, key).equals(df)
    import pyarrow as pa
    import pyarrow.parquet as pq

    forged = df.assign(f=label)
    table = pa.Table.from_pandas(forged)
    meta = json.loads(pq.read_schema(path).metadata[b"gearbench.cache"])
    meta["sha256"] = cache._frame_digest(forged)  # what an editor can recompute
    pq.write_table(table.replace_schema_metadata({**table.schema.metadata,
                                                  b"gearbench.cache": json.dumps(meta).encode()}), path)
    with caplog.at_level(logging.WARNING, logger="gearbench.bench.cache"):
        assert cache.read_table(path, key) is None
    assert "keyed digest" in caplog.text
    # the same for the .npz caches
    apath = root / "ds" / "tsa.npz"
    cache.write_array(apath, key, np.ones(4))
    with np.load(apath) as z:
        m = json.loads(str(z["meta"][()]))
    m["sha256"] = cache._array_digest(np.zeros(4))
    np.savez(apath, values=np.zeros(4), meta=np.array(json.dumps(m)))
    assert cache.read_array(apath, key) is None
    secret = root / ".gearbench-secret"
    assert secret.stat().st_mode & 0o777 == 0o600


def _manifest(folder: Path, recs) -> None:
    items = []
    for rec in recs:
        p = next(folder.rglob(f"seed{rec['seed']}-{rec['key'][:16]}.json"))
        items.append({"path": p.relative_to(folder).as_posix(), "key": rec["key"],
                      "sha256": runner._file_sha256(p)})
    (folder / "manifest.json").write_text(json.dumps({"benchmark": "t", "config_digest": "x", "records": items}))


def test_a_resealed_record_is_neither_shown_nor_reused(fake, tmp_path):
    ds, feats = fake
    out = tmp_path / "res"
    entry = ModelEntry(name="random")
    rec = runner.run_one(tasks.get("detect"), ds, feats, entry, 0, out)
    _manifest(out, [rec])
    assert len(runner.load_results(out)[0]) == 1
    path = next(out.rglob("seed0-*.json"))
    forged = dict(rec)
    forged["test"] = {**rec["test"], "score": rec["test"]["target"]}  # perfect scores
    path.write_text(json.dumps(runner.seal(forged)))                 # resealed with the public function
    _manifest(out, [rec])                                             # and its manifest entry updated
    with pytest.raises(ValueError, match="keyed digest"):
        runner.load_results(out)
    again = runner.run_one(tasks.get("detect"), ds, feats, entry, 0, out)
    assert not again.get("reused")
    assert again["test"]["score"] == rec["test"]["score"]


def test_a_record_whose_units_disagree_with_its_folds_is_refused(fake, tmp_path):
    """Every test.unit set to 0 (sealed with the folder's own secret, as a buggy writer would): refused."""
    from gearbench._secret import root_secret

    ds, feats = fake
    out = tmp_path / "res"
    rec = runner.run_one(tasks.get("detect"), ds, feats, ModelEntry(name="random"), 0, out)
    path = next(out.rglob("seed0-*.json"))
    bad = dict(rec, test={**rec["test"], "unit": [0] * len(rec["test"]["unit"])})
    path.write_text(json.dumps(runner.seal(bad, root_secret(out))))
    _manifest(out, [rec])
    with pytest.raises(ValueError, match=r"seed0-.*unit 0 in fold 0 is not among that fold's test units"):
        runner.load_results(out)
    bad = dict(rec, test={**rec["test"], "target": [2] * len(rec["test"]["unit"])})
    path.write_text(json.dumps(runner.seal(bad, root_secret(out))))
    _manifest(out, [rec])
    with pytest.raises(ValueError, match="targets must be 0 or 1"):
        runner.load_results(out)


# -- paths, ownership, locks ----------------------------------------------------------------------------
@pytest.mark.parametrize(("results", "match"), [
    ("", "is empty"), ("   ", "is empty"), (".", "config file's folder itself"),
    ("../../outside", r"leaves the config file's folder"), ("a/../../b", "leaves the config file's folder"),
    ("a\\u0000b", "NUL character")])
def test_bad_results_paths_are_refused_naming_the_key(tmp_path, results, match):
    cfg = tmp_path / "c.toml"
    cfg.write_text(TINY_RUN.format(name="c", seeds="[0]", results=results, root=tmp_path / "data",
                                   models='[[models]]\nname = "random"'))
    with pytest.raises(ValueError, match=rf"benchmark\.results.*{match}"):
        load_config(cfg)


def test_a_run_never_overwrites_a_users_files(tmp_path, capsys):
    from gearbench.bench import results_folder

    own = tmp_path / "res"
    own.mkdir()
    (own / "leaderboard.md").write_text("my notes")
    (own / "manifest.json").write_text('{"mine": true}')
    cfg = _config(tmp_path, "o")
    assert main(["run", str(cfg), "--workers", "1"]) == 2
    err = capsys.readouterr().err
    assert "already holds files that no gearbench run wrote" in err
    assert "'leaderboard.md'" in err
    assert (own / "leaderboard.md").read_text() == "my notes"
    assert (own / "manifest.json").read_text() == '{"mine": true}'
    assert sorted(p.name for p in own.iterdir()) == ["leaderboard.md", "manifest.json"]
    assert not (tmp_path / "data").exists()  # refused before any work
    # --out of the leaderboard command: the same rule
    res = tmp_path / "run"
    res.mkdir()
    (res / "manifest.json").write_text(json.dumps({"benchmark": "t", "config_digest": "x", "records": []}))
    with pytest.raises(ValueError, match="already holds files"):
        results_folder.take_folder(own, "--out")
    assert results_folder.take_folder(res) == res  # a folder an earlier run wrote is adopted
    assert (res / results_folder.MARKER).is_file()
    results_folder.claim(res, results_folder.OUTPUTS)  # its own manifest.json is gearbench's
    # in a folder gearbench owns, a file of an output's name that gearbench did not write is refused too
    new = tmp_path / "new"
    results_folder.claim(new, ["manifest.json"])
    (new / "leaderboard.md").write_text("mine")
    with pytest.raises(ValueError, match=r"'leaderboard.md' exist\(s\) but no gearbench run wrote them"):
        results_folder.claim(new, results_folder.OUTPUTS)
    assert (new / "leaderboard.md").read_text() == "mine"


def test_a_second_run_into_a_locked_folder_names_the_other_run(tmp_path, caplog):
    from gearbench.bench import results_folder

    folder = tmp_path / "res"
    holder = subprocess.Popen([sys.executable, "-c", "import sys, time; sys.stdin.read()"], stdin=subprocess.PIPE)
    try:
        results_folder.take_folder(folder)
        (folder / results_folder.LOCK).write_text(json.dumps(
            {"pid": holder.pid, "host": socket.gethostname(), "started": "2026-01-01T00:00:00Z", "benchmark": "other"}))
        with pytest.raises(ValueError, match=rf"in use by another run \(pid {holder.pid} on host .*, started "
                                             r"2026-01-01T00:00:00Z, benchmark 'other'\)"), \
                results_folder.lock(folder, "mine"):
            pass
    finally:
        holder.communicate(b"")
    # the holder has exited: its lock is stale and is taken over, then released
    with caplog.at_level(logging.WARNING, logger="gearbench.bench.results_folder"), \
            results_folder.lock(folder, "mine"):
        assert json.loads((folder / results_folder.LOCK).read_text())["pid"] == os.getpid()
        with results_folder.lock(folder, "mine"):  # the same process may take it again
            pass
        assert (folder / results_folder.LOCK).exists()
    assert "stale lock" in caplog.text
    assert not (folder / results_folder.LOCK).exists()


# -- bounds ---------------------------------------------------------------------------------------------
def test_boolean_seeds_are_refused(tmp_path):
    with pytest.raises(ValueError, match=r"benchmark\.seeds\[0\] = True must be an integer"):
        load_config(_config(tmp_path, "s", seeds="[true]"))
    with pytest.raises(ValueError, match=r"benchmark\.seeds\[0\] = 1\.0 must be an integer"):
        load_config(_config(tmp_path, "s", seeds="[1.0]"))


def test_hertz_torque_limit_matches_the_cylinder_contact_oracle():
    """Physical validation: the ISO 6336-2 form (Z_H, Z_E) against Hertz's line contact of two cylinders of
    the pitch-point radii, σ = sqrt(F'·E*/(π·R*)), F' = F_t/(b·cos α), E* = E/(2(1−ν²)), R* = ρ1ρ2/(ρ1+ρ2),
    ρi = r_i sin α.  The two are the same equation rearranged: tolerance 1e-9 relative (rounding)."""
    import math

    for name in presets.names():
        s = presets.get(name)
        t = presets.hertz_torque_limit(s.pair, s.material)
        a = s.pinion.pressure_angle
        rho1, rho2 = s.pinion.pitch_radius * math.sin(a), s.gear.pitch_radius * math.sin(a)
        f_line = t / s.gear.pitch_radius / (s.pinion.face_width * math.cos(a))
        e_star = s.material.youngs_modulus / (2 * (1 - s.material.poisson_ratio ** 2))
        sigma = math.sqrt(f_line * e_star / (math.pi * rho1 * rho2 / (rho1 + rho2)))
        assert sigma == pytest.approx(presets.CONTACT_STRESS_MAX, rel=1e-9)
        assert t > 5 * s.load_torque  # the presets' own loads are well inside


def test_absurd_loads_are_refused_naming_the_key_and_the_limit(tmp_path):
    with pytest.raises(ValueError, match=r"load_torque = 1e\+30 N m is above 433 N m.*Hertzian contact stress"):
        presets.get("A").with_(load_torque=1e30)
    cfg = tmp_path / "c.toml"
    cfg.write_text(TINY_RUN.format(name="c", seeds="[0]", results="res", root="data",
                                   models='[[models]]\nname = "random"').replace("loads_nm = [60.0]",
                                                                                 "loads_nm = [1e30]"))
    with pytest.raises(ValueError, match=r"datasets\.tiny\.loads_nm.*1e\+30 N m is above 433 N m"):
        load_config(cfg)
    from gearbench.envs.gear_inspection import GearInspectionEnv

    with pytest.raises(ValueError, match=r"loads \(1e\+30 N m\) x peak factor 3.*above 433 N m"):
        GearInspectionEnv(loads=(1e30,))


def test_speeds_are_bounded_by_the_rim_speed_at_which_steel_yields():
    """Physical bound: a thin ring of density ρ spinning at rim speed v carries the hoop stress ρ·v²
    (centripetal force of an element, ρ·A·v²/r, balanced by 2·σ·A·sin(dθ/2)); steel yields at v = 339 m/s
    for R_e = 900 MPa.  A large custom gear pair at 5000 rad/s (tip speed 1550 m/s) is refused naming
    speed_p; both presets stay valid over the whole SPEED_RANGE."""
    import math

    from gearbench.geometry import Gear, GearPair

    a = presets.get("A")
    v = presets.rim_speed_limit(a.material)
    assert a.material.density * v ** 2 == pytest.approx(presets.YIELD_STRENGTH, rel=1e-12)
    for name in presets.names():
        presets.get(name).with_(speed_p=presets.SPEED_RANGE[1])
    big = GearPair(*(Gear(module=0.01, n_teeth=z, pressure_angle=math.radians(20), face_width=0.05, bore_radius=0.05)
                     for z in (60, 90)))
    with pytest.raises(ValueError, match=r"speed_p = 5000 rad/s gives a tip speed of 1550 m/s, above 339 m/s"):
        a.with_(pair=big, speed_p=5000.0)
    w = v / big.pinion.tip_radius  # the pinion's tip is the faster: r1 + m > (r2 + m)·z1/z2
    a.with_(pair=big, speed_p=0.99 * w)
    with pytest.raises(ValueError, match="speed_p"):
        a.with_(pair=big, speed_p=1.01 * w)


# -- unclear errors, rewritten ------------------------------------------------------------------------------
def test_env_errors_name_the_argument(tmp_path):
    from gearbench.envs.gear_inspection import GearInspectionEnv

    with pytest.raises(ValueError, match=r"loads: a load of 0 N m leaves the teeth unloaded") as exc:
        GearInspectionEnv(loads=(0.0,))
    assert "snr" not in str(exc.value).lower()
    with pytest.raises(TypeError, match=r"features = 'raw_rms' must be a sequence.*not one string"):
        GearInspectionEnv(features="raw_rms")


def test_step_after_truncation_is_refused(tmp_path):
    from gearbench.envs.gear_inspection import GearInspectionEnv
    from tests.test_faults_env import TINY

    env = GearInspectionEnv(cache_dir=str(tmp_path), **{**TINY, "horizon": 2})
    env.reset(seed=0)
    env.step(0)
    *_, truncated, _ = env.step(0)
    assert truncated
    with pytest.raises(RuntimeError, match=r"step\(\) after the episode was truncated.*call reset\(\)"):
        env.step(0)
    env.reset(seed=1)
    env.step(0)  # a new episode steps again


@pytest.mark.parametrize(("argv", "match"), [
    (["leaderboard", "R", "--n-boot", "1000000000"],
     r"--n-boot = 1000000000 is outside the allowed range \[100, 100000\]"),
    (["leaderboard", "R", "--n-boot", "0"], r"--n-boot = 0 is outside the allowed range"),
    (["leaderboard", "R", "--n-boot", "1e9"], r"--n-boot = '1e9' is not an integer"),
    (["run", "C", "--workers", "0"], r"--workers = 0 is outside the allowed range \[1, 1024\]"),
    (["run", "C", "--workers", "-2"], r"--workers = -2 is outside the allowed range"),
    (["run", "C", "--jobs", "0"], r"--jobs = 0 is outside the allowed range"),
    (["dataset", "build", "S", "--workers", "0"], r"--workers = 0 is outside the allowed range"),
])
def test_cli_flags_have_the_ranges_of_the_config(argv, match, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert len(capsys.readouterr().err.splitlines()) == 0
    import re

    assert re.search(match, err), err


def test_dataset_build_given_a_benchmark_config_says_what_it_got(tmp_path, capsys):
    cfg = _config(tmp_path, "bench")
    assert main(["dataset", "build", str(cfg), "--root", str(tmp_path / "d")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "is a benchmark config, not a dataset spec" in err
    assert f"gearbench run {cfg}" in err
    assert "['tiny']" in err


def test_a_nul_in_a_path_names_it(tmp_path):
    from gearbench._untrusted import regular_file

    with pytest.raises(ValueError, match="model weights 'a\\\\x00b': the path holds a NUL character"):
        regular_file("a\x00b", "model weights")
    with pytest.raises(ValueError, match="NUL"):
        load_config(str(tmp_path / "a\x00b.toml"))


def test_an_unreachable_scheduler_names_the_flag(tmp_path):
    """A Dask scheduler that does not answer: the error names --scheduler, not the dataset folder."""
    dask = pytest.importorskip("dask")
    pytest.importorskip("distributed")
    from gearbench.datasets import DatasetSpec, build
    from tests.test_bench import TINY

    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}), \
            pytest.raises(ValueError, match=r"--scheduler 'tcp://127.0.0.1:9'.*cannot connect") as exc:
        build(DatasetSpec(**TINY), tmp_path, scheduler="tcp://127.0.0.1:9", progress=False)
    assert "--root" not in str(exc.value)


def test_every_claim_of_the_threat_model_names_a_test_that_exists():
    """docs/threat_model.md: each table row names at least one test, and each named test is defined."""
    import re

    text = (REPO / "docs" / "threat_model.md").read_text()
    rows = [line for line in text.splitlines() if line.startswith("| ") and not line.startswith(("| claim", "| source"))
            and not set(line) <= set("|- ")]
    claims = [r for r in rows if r.count("|") == 4]
    assert len(claims) >= 20
    for row in claims:
        assert "tests/" in row, row
    named = 0
    for line in text.splitlines():
        current = None
        for m in re.finditer(r"`(tests/[\w/]+\.py)?::(test_\w+)`", line):
            current = m.group(1) or current
            assert current, line
            src = (REPO / current).read_text()
            assert re.search(rf"^def {m.group(2)}\(", src, re.M), f"{current}::{m.group(2)} does not exist"
            named += 1
    assert named >= 30


def test_cached_builds_once_rebuilds_a_corrupt_file_and_writes_nothing_on_failure(tmp_path, caplog):
    """``cache.cached``: a valid file is returned unbuilt; a flipped byte is rebuilt; a failing build writes nothing."""
    folder = tmp_path / "datasets" / "ds"
    key = {"kind": "tsa", "dataset_digest": "d"}
    calls = []

    def build():
        calls.append(1)
        return np.arange(6.0)

    a = cache.cached(folder, "tsa", key, ".npz", build)
    b = cache.cached(folder, "tsa", key, ".npz", build)
    assert len(calls) == 1
    assert np.array_equal(a, b)
    path = cache.cache_path(folder, "tsa", key, ".npz")
    raw = bytearray(path.read_bytes())
    raw[len(raw) // 2] ^= 0xFF
    path.write_bytes(bytes(raw))
    with caplog.at_level(logging.WARNING, logger="gearbench.bench.cache"):
        assert np.array_equal(cache.cached(folder, "tsa", key, ".npz", build), np.arange(6.0))
    assert len(calls) == 2
    assert "rebuilding" in caplog.text
    df = pd.DataFrame({"f": [1.0, 2.0]})
    assert cache.cached(folder, "features", key, ".parquet", lambda: df).equals(df)
    assert cache.cached(folder, "features", key, ".parquet", lambda: 1 / 0).equals(df)

    def fail():
        raise ValueError("refused")

    other = {**key, "dataset_digest": "e"}
    with pytest.raises(ValueError, match="refused"):
        cache.cached(folder, "tsa", other, ".npz", fail)
    assert not cache.cache_path(folder, "tsa", other, ".npz").exists()
    with pytest.raises(ValueError, match="suffix"):
        cache.cached(folder, "tsa", key, ".pkl", build)
