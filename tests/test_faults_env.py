"""Fault injection for the maintenance environment and its policies: crafted model files run
nothing, damaged or stale feature banks are rebuilt, bad actions are refused, a missing optional
dependency is reported before long work, an interrupted evaluation resumes.  Faults are real: payloads
that would create a marker file if unpickled, bytes flipped on disk, files truncated, a real SIGKILL."""

from __future__ import annotations

import base64
import io
import json
import logging
import os
import pickle
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

from gearbench.cli import main
from gearbench.envs import measurement, model_files
from gearbench.envs.gear_inspection import GearInspectionEnv
from tests._tiny_env import MEAS, tiny_config

TINY = tiny_config(speeds_rpm=(2400.0,), loads=(40.0,), horizon=30)
REPO = Path(__file__).resolve().parents[1]


class _Payload:
    """Unpickling this object creates ``path`` (what a crafted file would do with os.system)."""

    def __init__(self, path):
        self.path = str(path)

    def __reduce__(self):
        return (Path.touch, (Path(self.path),))


def _live(payload: bytes, marker: Path, loads) -> None:
    """Prove the payload is live: unpickling it (here, on purpose) creates the marker; then remove it."""
    loads(payload)
    assert marker.exists(), "the payload must be able to run for the test to mean anything"
    marker.unlink()


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return str(tmp_path_factory.mktemp("bank"))


@pytest.fixture
def env_config(tmp_path, cache):
    cfg = tmp_path / "env.json"
    cfg.write_text(json.dumps({**TINY, "cache_dir": cache}))
    return cfg


# ---------------------------------------------------------------------------------------------- model files
def _crafted_sb3_zip(path: Path, marker: Path) -> None:
    """A stable-baselines3-style zip whose ``data`` holds a cloudpickle ':serialized:' entry and whose
    ``policy.pth`` is a pickle: both create ``marker`` when unpickled."""
    import cloudpickle

    blob = cloudpickle.dumps(_Payload(marker))
    _live(blob, marker, cloudpickle.loads)
    data = {"policy_class": {":type:": "<class 'abc.ABCMeta'>",
                             ":serialized:": base64.b64encode(blob).decode()},
            "observation_space": {":serialized:": base64.b64encode(blob).decode()}}
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("data", json.dumps(data))
        z.writestr("policy.pth", pickle.dumps(_Payload(marker)))
        z.writestr("pytorch_variables.pth", pickle.dumps(_Payload(marker)))
        z.writestr("_stable_baselines3_version", "2.9.2")


def test_crafted_sb3_zip_runs_nothing_through_the_cli(tmp_path, env_config):
    marker = tmp_path / "pwned"
    model = tmp_path / "crafted.zip"
    _crafted_sb3_zip(model, marker)
    rc = main(["policy", "eval", "--model", str(model), "--policies", "learned", "--env-config", str(env_config),
               "--out", str(tmp_path / "out"), "--episodes", "2", "--no-progress"])
    assert rc == 2
    assert not marker.exists()
    assert not (tmp_path / "out").exists()  # refused before any work


def test_crafted_zip_and_renamed_zip_are_refused_by_the_loader(tmp_path):
    from baselines import rl

    marker = tmp_path / "pwned"
    model = tmp_path / "crafted.zip"
    _crafted_sb3_zip(model, marker)
    with pytest.raises(ValueError, match=r"\.zip files are not loaded"):
        rl.load_model(model)
    renamed = tmp_path / "crafted.npz"  # the same bytes under our extension: no JSON beside it
    renamed.write_bytes(model.read_bytes())
    with pytest.raises(ValueError, match="does not exist"):
        rl.load_model(renamed)
    assert not marker.exists()


@pytest.fixture(scope="module")
def tiny_model(tmp_path_factory, cache):
    pytest.importorskip("stable_baselines3")
    from baselines import rl

    out = tmp_path_factory.mktemp("model") / "m"
    rl.train(out, env_kwargs={**TINY, "cache_dir": cache}, total_timesteps=256, n_envs=1, n_steps=128,
             batch_size=64, n_epochs=1, progress=False)
    return out


def test_model_round_trip_gives_the_trained_network(tiny_model):
    """Saved arrays → rebuilt policy: identical weights and identical action probabilities."""
    import torch

    from baselines import rl

    policy, meta = rl.load_model(tiny_model.with_suffix(".npz"))
    with np.load(tiny_model.with_suffix(".npz"), allow_pickle=False) as z:
        for k, t in policy.state_dict().items():
            np.testing.assert_array_equal(t.numpy(), z[k])
    x = torch.as_tensor(np.random.default_rng(0).standard_normal((5, meta["obs_size"])).astype(np.float32))
    p1 = policy.get_distribution(x).distribution.probs
    p2 = rl.load_model(tiny_model)[0].get_distribution(x).distribution.probs
    torch.testing.assert_close(p1, p2)


def test_model_weights_with_a_pickled_array_are_refused(tmp_path, tiny_model):
    """An object array in the .npz (with a matching digest in the JSON) is never unpickled."""
    from baselines import rl

    marker = tmp_path / "pwned"
    _live(pickle.dumps(_Payload(marker)), marker, pickle.loads)
    meta = json.loads(tiny_model.with_suffix(".json").read_text())
    with np.load(tiny_model.with_suffix(".npz"), allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    first = sorted(arrays)[0]
    obj = np.empty(arrays[first].shape, dtype=object)
    obj.flat[0] = _Payload(marker)
    arrays[first] = obj
    bad = tmp_path / "bad"
    with open(bad.with_suffix(".npz"), "wb") as fh:
        np.savez(fh, **arrays)  # savez pickles the object array
    meta["weights_sha256"] = model_files.sha256(bad.with_suffix(".npz"))
    bad.with_suffix(".json").write_text(json.dumps(meta))
    with pytest.raises(ValueError, match=r"bad.npz.*holds Python objects.*never pickles"):
        rl.load_model(bad)
    assert not marker.exists()


@pytest.mark.parametrize(("edit", "match"), [
    (lambda m: m["network"].update(activation="os.system"), "activation"),
    (lambda m: m["network"].update(net_arch=[64, 10 ** 9]), "net_arch"),
    (lambda m: m.update(algo="__import__('os').system"), "algo"),
    (lambda m: m.update(format="sb3"), "format"),
    (lambda m: m["observation"].update(n_stack=True), "n_stack"),
    (lambda m: m.update(obs_size=7), "obs_size"),
])
def test_model_metadata_is_validated_field_by_field(tmp_path, tiny_model, edit, match):
    from baselines import rl

    meta = json.loads(tiny_model.with_suffix(".json").read_text())
    edit(meta)
    bad = tmp_path / "m"
    bad.with_suffix(".json").write_text(json.dumps(meta))
    bad.with_suffix(".npz").write_bytes(tiny_model.with_suffix(".npz").read_bytes())
    with pytest.raises(ValueError, match=match):
        rl.load_model(bad)


def test_model_with_flipped_weight_bytes_is_refused(tmp_path, tiny_model):
    from baselines import rl

    bad = tmp_path / "m"
    bad.with_suffix(".json").write_bytes(tiny_model.with_suffix(".json").read_bytes())
    raw = bytearray(tiny_model.with_suffix(".npz").read_bytes())
    raw[len(raw) // 2] ^= 0xFF
    bad.with_suffix(".npz").write_bytes(bytes(raw))
    with pytest.raises(ValueError, match="SHA-256"):
        rl.load_model(bad)


# ---------------------------------------------------------------------------------------------- feature banks
def _bank(cache, **kw):
    measurement._BANKS.clear()  # a new process would read the file again
    return GearInspectionEnv(cache_dir=cache, **{**TINY, **kw}).bank


def test_bank_key_follows_simulator_and_features_versions(monkeypatch, cache):
    import gearbench.dynamics.settings as settings_mod
    import gearbench.features as features_mod

    env = GearInspectionEnv(cache_dir=cache, **TINY)
    spec = measurement.FeatureBank.spec(env.system, env.growth, env.settings, env.speeds_rpm, env.loads,
                                        env.n_depths, env.n_draws, env.features, env.bank_seed)
    key = measurement.FeatureBank.key_of(spec)
    assert spec["simulation_digest"] == env.settings.simulation.digest()
    monkeypatch.setattr(features_mod, "FEATURES_VERSION", "999")
    spec2 = measurement.FeatureBank.spec(env.system, env.growth, env.settings, env.speeds_rpm, env.loads,
                                         env.n_depths, env.n_draws, env.features, env.bank_seed)
    assert measurement.FeatureBank.key_of(spec2) != key
    monkeypatch.undo()
    monkeypatch.setattr(settings_mod, "SIMULATOR_VERSION", "999")
    spec3 = measurement.FeatureBank.spec(env.system, env.growth, env.settings, env.speeds_rpm, env.loads,
                                         env.n_depths, env.n_draws, env.features, env.bank_seed)
    assert measurement.FeatureBank.key_of(spec3) != key
    for change in ({"bank_seed": 3}, {"n_draws": 17}, {"loads": (41.0,)}, {"measurement": {**MEAS, "snr_db": 9.0}},
                   {"features": ("residual_rms",)}, {"growth": {"critical_depth": 1.7e-3}}):
        e = GearInspectionEnv(cache_dir=None, **{**TINY, **change})
        assert e.bank.key != key, change


@pytest.mark.parametrize("damage", ["flip", "truncate", "empty", "foreign", "pickled"])
def test_damaged_or_foreign_bank_file_is_rebuilt(tmp_path, damage, caplog):
    cache = str(tmp_path / "c")
    good = _bank(cache)
    path, values = good.path, good.values.copy()
    raw = path.read_bytes()
    marker = tmp_path / "pwned"
    if damage == "flip":
        b = bytearray(raw)
        for i in range(len(b) // 3, len(b) // 3 + 8):
            b[i] ^= 0xA5
        path.write_bytes(bytes(b))
    elif damage == "truncate":
        path.write_bytes(raw[: len(raw) // 2])
    elif damage == "empty":
        path.write_bytes(b"")
    elif damage == "foreign":  # another bank's (valid) file under this bank's name
        other = _bank(cache, bank_seed=5)
        path.write_bytes(other.path.read_bytes())
    else:  # a pickled payload in place of the metadata
        _live(pickle.dumps(_Payload(marker)), marker, pickle.loads)
        with np.load(io.BytesIO(raw)) as z:
            arrays = {k: z[k] for k in z.files}
        meta = np.empty((), dtype=object)
        meta[()] = _Payload(marker)
        arrays["metadata"] = meta
        with open(path, "wb") as fh:
            np.savez(fh, **arrays)
    with caplog.at_level(logging.WARNING, logger="gearbench.envs.measurement"):
        again = _bank(cache)
    assert "rebuilding" in caplog.text
    np.testing.assert_array_equal(again.values, values)  # rebuilt: the same numbers (same seed)
    assert not marker.exists()
    measurement.FeatureBank.load(path, again.spec)  # the rewritten file is valid again


# ---------------------------------------------------------------------------------------------- actions
@pytest.mark.parametrize(("action", "exc"), [(1.7, TypeError), ("1", TypeError), (np.float64(1.0), TypeError),
                                             (1.0, TypeError), (True, TypeError), (None, TypeError),
                                             (np.array([1]), TypeError), (3, ValueError), (-1, ValueError),
                                             (np.int64(7), ValueError)])
def test_bad_actions_are_refused_naming_the_action(cache, action, exc):
    env = GearInspectionEnv(cache_dir=cache, **TINY)
    env.reset(seed=0)
    with pytest.raises(exc, match=r"action = .*0 \(keep\), 1 \(inspect\), 2 \(replace\)"):
        env.step(action)


@pytest.mark.parametrize("action", [0, np.int64(1), np.int32(2), np.uint8(0), np.array(1)])
def test_integer_actions_of_numpy_are_accepted(cache, action):
    env = GearInspectionEnv(cache_dir=cache, **TINY)
    env.reset(seed=0)
    _, _, _, _, info = env.step(action)
    assert info["action"] == int(action)


# ---------------------------------------------------------------------------------------------- processes
def _run(code: str, tmp_path, timeout=120):
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    return subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True,
                          timeout=timeout)


@pytest.mark.parametrize("action", ["train", "eval"])
def test_missing_optional_dependency_is_reported_before_long_work(tmp_path, action):
    """stable-baselines3 made unimportable in a fresh interpreter: one line naming the extra, exit 2, and no
    feature bank was built (the check comes first)."""
    cfg = tmp_path / "env.json"
    cfg.write_text(json.dumps({**TINY, "cache_dir": str(tmp_path / "bank")}))
    argv = (["policy", "train", "--timesteps", "100"] if action == "train"
            else ["policy", "eval", "--policies", "learned", "--episodes", "2"])
    argv += ["--env-config", str(cfg), "--out", str(tmp_path / "out")]
    code = ("import sys; sys.modules['stable_baselines3'] = None\n"
            f"from gearbench.cli import main; sys.exit(main({argv!r}))")
    p = _run(code, tmp_path)
    assert p.returncode == 2, p.stderr
    assert 'pip install "gearbench[rl]"' in p.stderr
    assert "stable_baselines3" in p.stderr
    assert "Traceback" not in p.stderr
    assert not (tmp_path / "bank").exists()
    assert not (tmp_path / "out").exists()


def test_sigkill_during_eval_then_resume_keeps_finished_records(tmp_path, cache):
    """A real SIGKILL in the middle of `policy eval`; the rerun reuses every record written before it."""
    cfg = tmp_path / "env.json"
    cfg.write_text(json.dumps({**TINY, "cache_dir": cache, "horizon": 100}))
    out = tmp_path / "out"
    argv = ["policy", "eval", "--env-config", str(cfg), "--episodes", "100", "--tune-episodes", "2", "--out",
            str(out), "--policies", "run_to_failure,periodic_replacement,feature_threshold", "--no-progress",
            "--no-bias"]
    code = f"import sys; from gearbench.cli import main; sys.exit(main({argv!r}))"
    proc = subprocess.Popen([sys.executable, "-c", code], cwd=tmp_path, env={**os.environ, "PYTHONPATH": str(REPO)},
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    first = out / "run_to_failure.json"
    t0 = time.monotonic()
    while not first.exists() and proc.poll() is None and time.monotonic() - t0 < 120:
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert first.exists(), "the first record should have been written before the kill"
    stamp = json.loads(first.read_text())["created"]
    assert main(argv) == 0
    assert json.loads(first.read_text())["created"] == stamp
    for name in ("periodic_replacement", "feature_threshold"):
        rec = json.loads((out / f"{name}.json").read_text())
        assert rec["metrics"]["episodes"] == 100


def test_corrupt_tuning_and_record_files_are_recomputed(tmp_path, cache):
    cfg = tmp_path / "env.json"
    cfg.write_text(json.dumps({**TINY, "cache_dir": cache}))
    out = tmp_path / "out"
    out.mkdir()
    (out / "tuning.json").write_text("{not json")
    (out / "periodic_replacement.json").write_bytes(b"\x00\xff garbage")
    argv = ["policy", "eval", "--env-config", str(cfg), "--episodes", "4", "--tune-episodes", "2", "--out", str(out),
            "--policies", "periodic_replacement", "--no-progress", "--no-bias"]
    assert main(argv) == 0
    assert json.loads((out / "tuning.json").read_text())["policies"]["periodic_replacement"]["params"]
    assert json.loads((out / "periodic_replacement.json").read_text())["metrics"]["episodes"] == 4
