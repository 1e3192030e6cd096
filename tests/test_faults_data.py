"""Fault injection on stored datasets: every fault is real — bytes
flipped, files truncated or deleted on disk, folders swapped, a real SIGKILL of a real build with
worker processes, real concurrent writer processes, folders the kernel refuses to write — and each
must be detected (an error naming the shard or file and the repair command), refused, or survived,
with nothing silently wrong: a repaired dataset has byte-identical manifest and signals.

One tiny dataset (3 units, 1 speed, 2 depths, 1 revolution at 30 kHz) is built once; each test
damages its own copy.
"""

import functools
import json
import multiprocessing as mp
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from gearbench import datasets as D
from gearbench._io import sha256_bytes, sha256_file, temporary_dir
from gearbench.cli import main
from gearbench.datasets import builder, integrity, store

SPEC = {"name": "faults", "preset": "A", "scenarios": ["uniform"], "depths_mm": [0.0, 1.0], "speeds_rpm": [1800.0],
        "loads_nm": [60.0], "snr_db": [20.0], "draws": 1, "units": 3, "revolutions": 1, "fs": 30000.0,
        "points_per_mesh": 20, "n_slices": 4}
REPO = Path(D.__file__).resolve().parents[2]
ENV = {**os.environ, "PYTHONPATH": str(REPO)}


def _spec_toml(path: Path, **changes) -> Path:
    spec = {**SPEC, **changes}
    lines = ["[dataset]"] + [f"{k} = {json.dumps(v)}" for k, v in spec.items()]
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture(scope="module")
def pristine(tmp_path_factory):
    """The tiny dataset, built once: folder, manifest bytes, all signals, metadata."""
    spec = D.DatasetSpec(**SPEC)
    folder = D.build(spec, tmp_path_factory.mktemp("pristine"), workers=1, progress=False)
    ds = D.Dataset.open(folder, full=True)
    return {"spec": spec, "folder": folder, "manifest": (folder / "manifest.json").read_bytes(),
            "signals": ds.signals(), "meta": ds.meta}


@pytest.fixture
def copy(pristine, tmp_path) -> Path:
    folder = tmp_path / "root" / pristine["folder"].name
    shutil.copytree(pristine["folder"], folder)
    return folder


def _flip(path: Path, at: float = 0.5) -> None:
    """Invert one byte of ``path`` in place (at the given fraction of its length)."""
    with open(path, "r+b") as f:
        f.seek(int(os.path.getsize(path) * at))
        b = f.read(1)
        f.seek(-1, os.SEEK_CUR)
        f.write(bytes([b[0] ^ 0xFF]))


def _inodes(folder: Path) -> dict:
    """Shard name -> (inode, mtime) of its shard.json: changes exactly when the shard is rewritten."""
    out = {}
    for d in sorted((folder / "shards").iterdir()):
        try:
            st = (d / "shard.json").stat()
            out[d.name] = (st.st_ino, st.st_mtime_ns)
        except FileNotFoundError:
            out[d.name] = None
    return out


def _assert_repaired(folder: Path, pristine, rebuilt: set, before: dict) -> None:
    """After ``build``: exactly the shards in ``rebuilt`` were rewritten, the manifest is byte-identical
    to the pristine one (no digest re-issued for bad data) and every signal equals the original."""
    after = _inodes(folder)
    assert {s for s in after if after[s] != before.get(s)} == {f"{i:05d}" for i in rebuilt}
    assert (folder / "manifest.json").read_bytes() == pristine["manifest"]
    ds = D.Dataset.open(folder, full=True)
    np.testing.assert_array_equal(ds.signals(), pristine["signals"])
    assert D.verify(folder, full=True).ok
    assert not [p for p in (folder / "shards").iterdir() if p.name.startswith(".")]


# -- damaged files: detected on open, named, repaired by build ---------------------------------------
def _chunk(folder, shard=1):
    """The Zarr chunk holding the signals of ``shard`` (one chunk per shard)."""
    return folder / "shards" / f"{shard:05d}" / "signals.zarr" / "c.0.0"


FAULTS = {
    "flipped chunk byte": (lambda f: _flip(_chunk(f)), "shard 00001", "c.0.0 changed", {1}),
    "deleted chunk": (lambda f: _chunk(f).unlink(), "shard 00001", "c.0.0 is missing", {1}),
    "truncated chunk": (lambda f: os.truncate(_chunk(f), 100), "shard 00001", "instead of", {1}),
    "empty chunk": (lambda f: os.truncate(_chunk(f, 2), 0), "shard 00002", "c.0.0 is empty", {2}),
    "flipped rows table": (lambda f: _flip(f / "shards/00000/rows.parquet"), "shard 00000", "rows.parquet changed",
                           {0}),
    "deleted zarr metadata": (lambda f: (f / "shards/00001/signals.zarr/zarr.json").unlink(), "shard 00001",
                              "zarr.json is missing", {1}),
    "empty shard index": (lambda f: os.truncate(f / "shards/00002/shard.json", 0), "shard 00002",
                          "shard.json is empty", {2}),
    "extra file in a shard": (lambda f: (f / "shards/00000/signals.zarr/.zarray").write_text("{}"), "shard 00000",
                              ".zarray is not a file of this shard", {0}),
    "flipped recordings.parquet": (lambda f: _flip(f / "recordings.parquet"), "recordings.parquet", "changed",
                                   set()),
    "empty recordings.parquet": (lambda f: os.truncate(f / "recordings.parquet", 0), "recordings.parquet",
                                 "is empty", set()),
    "deleted recordings.parquet": (lambda f: (f / "recordings.parquet").unlink(), "recordings.parquet", "missing",
                                   set()),
    "flipped spec.json": (lambda f: _flip(f / "spec.json", 0.3), "spec.json", "changed", set()),
    "edited manifest": (lambda f: (f / "manifest.json").write_text(
        (f / "manifest.json").read_text().replace('"n_records": 6', '"n_records": 7')), "manifest.json",
        "does not match its own digest", set()),
    "empty manifest": (lambda f: os.truncate(f / "manifest.json", 0), "manifest.json", "is empty", set()),
    "flipped manifest": (lambda f: _flip(f / "manifest.json", 0.02), "manifest.json", "", set()),
    "deleted shard": (lambda f: shutil.rmtree(f / "shards/00001"), "shard 00001", "is missing", {1}),
}


@pytest.mark.parametrize("fault", list(FAULTS))
def test_damage_is_detected_named_and_repaired(fault, copy, pristine):
    damage, where, what, rebuilt = FAULTS[fault]
    D.Dataset.open(copy)  # verified once: the stat-keyed record must not hide what follows
    before = _inodes(copy)
    damage(copy)
    with pytest.raises(D.DatasetIntegrityError) as err:
        D.Dataset.open(copy)
    msg = str(err.value)
    assert where in msg
    assert what in msg
    assert f"gearbench dataset build {copy}" in msg
    assert D.verify(copy).bad_shards == sorted(rebuilt)
    D.build(pristine["spec"], copy.parent, workers=1, progress=False)
    _assert_repaired(copy, pristine, rebuilt, before)


def test_cli_verify_names_each_bad_shard_and_build_repairs_them(copy, pristine, capsys):
    before = _inodes(copy)
    _flip(_chunk(copy, 0))
    _chunk(copy, 2).unlink()
    assert main(["dataset", "verify", str(copy)]) == 1
    out = capsys.readouterr().out
    assert "shard 00000: signals.zarr/c.0.0 changed" in out
    assert "shard 00002: signals.zarr/c.0.0 is missing" in out
    assert "shard 00001" not in out
    assert f"repair: gearbench dataset build {copy}" in out
    assert main(["dataset", "build", str(copy), "--workers", "1"]) == 0
    assert "verified" in capsys.readouterr().out
    _assert_repaired(copy, pristine, {0, 2}, before)
    assert main(["dataset", "verify", str(copy)]) == 0
    assert "ok (3 shards" in capsys.readouterr().out


def test_swapped_shards_are_detected_and_rebuilt(copy, pristine):
    before = _inodes(copy)
    s = copy / "shards"
    os.rename(s / "00000", s / "tmp")
    os.rename(s / "00002", s / "00000")
    os.rename(s / "tmp", s / "00002")
    with pytest.raises(D.DatasetIntegrityError, match=r"holds shard 2 .shards swapped"):
        D.Dataset.open(copy)
    assert D.verify(copy).bad_shards == [0, 2]
    D.build(pristine["spec"], copy.parent, workers=1, progress=False)
    _assert_repaired(copy, pristine, {0, 2}, before)


def test_a_renamed_or_swapped_dataset_folder_is_refused(copy, pristine):
    other = copy.parent / "faults-000000000000"
    os.rename(copy, other)
    with pytest.raises(D.DatasetIntegrityError,
                       match=r"describes dataset 'faults-[0-9a-f]{12}', not 'faults-000000000000' .dataset folders"):
        D.Dataset.open(other)
    (other / "manifest.json").unlink()
    with pytest.raises(D.DatasetIntegrityError, match=r"spec.json: names the folder"):
        D.Dataset.open(other)


@pytest.mark.parametrize("fault", ["flipped chunk", "swapped shards"])
def test_rebuild_after_deleting_the_manifest_issues_no_digest_for_bad_data(fault, copy, pristine):
    """The manifest is gone, so shards are checked against their own shard.json before it is rewritten."""
    before = _inodes(copy)
    (copy / "manifest.json").unlink()
    if fault == "flipped chunk":
        _flip(_chunk(copy, 2))
        rebuilt = {2}
    else:
        s = copy / "shards"
        os.rename(s / "00000", s / "tmp")
        os.rename(s / "00001", s / "00000")
        os.rename(s / "tmp", s / "00001")
        rebuilt = {0, 1}
    with pytest.raises(D.DatasetIntegrityError, match=r"manifest.json: is missing"):
        D.Dataset.open(copy)
    D.build(pristine["spec"], copy.parent, workers=1, progress=False)
    _assert_repaired(copy, pristine, rebuilt, before)


def test_damage_after_open_is_caught_when_the_signals_are_read(copy, pristine):
    """A chunk deleted after the dataset was opened (Zarr would read zeros) or flipped: the read itself
    checks each shard's decoded signals against the manifest."""
    ds = D.Dataset.open(copy)
    np.testing.assert_array_equal(ds.signals([0, 1]), pristine["signals"][:2])
    _chunk(copy, 1).unlink()
    with pytest.raises(D.DatasetIntegrityError, match="shard 00001: signals differ from their digest"):
        ds.signals()
    _flip(_chunk(copy, 2), 0.7)
    with pytest.raises(D.DatasetIntegrityError, match="shard 00002: signals"):
        ds.signals([4, 5])
    np.testing.assert_array_equal(ds.signals([0, 1]), pristine["signals"][:2])  # shard 0 is intact


def test_the_verification_record_rehashes_any_file_touched_since(copy):
    """After a full check, open() hashes nothing unchanged; a file whose bytes and mtime are the same
    but which was touched (its ctime moved) is hashed again."""
    full = D.verify(copy, full=True)
    assert full.ok
    assert full.bytes_hashed == full.bytes_total > 0
    again = D.verify(copy)
    assert again.ok
    assert again.bytes_hashed == 0
    assert again.files == full.files
    chunk = _chunk(copy, 0)
    st = chunk.stat()
    os.utime(chunk, ns=(st.st_atime_ns, st.st_mtime_ns))  # same bytes, same mtime, new ctime
    third = D.verify(copy)
    assert third.ok
    assert third.bytes_hashed == st.st_size


def test_a_forged_verification_record_cannot_change_a_score(copy, pristine):
    """The stat-keyed record lets open() skip hashing; if someone rewrites it to cover a flipped chunk,
    open() trusts it, but reading the signals and a full verify still refuse."""
    D.Dataset.open(copy)
    chunk = _chunk(copy, 1)
    _flip(chunk)
    rec = json.loads((copy / "verified.json").read_text())
    st = os.stat(chunk)
    rel = "shards/00001/signals.zarr/c.0.0"
    rec["files"][rel][:4] = [st.st_size, st.st_mtime_ns, st.st_ctime_ns, st.st_ino]
    rec["sha256"] = sha256_bytes(json.dumps(rec["files"], sort_keys=True, separators=(",", ":")).encode())
    (copy / "verified.json").write_text(json.dumps(rec))
    ds = D.Dataset.open(copy)  # the forged record is believed ...
    with pytest.raises(D.DatasetIntegrityError, match="shard 00001"):
        ds.signals()  # ... but no score can be computed from the flipped bytes
    assert D.verify(copy, full=True).bad_shards == [1]


def test_an_old_format_dataset_is_refused_with_the_rebuild_command(copy):
    m = json.loads((copy / "manifest.json").read_text())
    m.pop("format")
    (copy / "manifest.json").write_text(json.dumps(m))
    with pytest.raises(D.DatasetIntegrityError, match=r"storage format 1, .* must be rebuilt"):
        D.Dataset.open(copy)


# -- the loader audit: nothing read can run code ---------------------------------------------------
def _reseal(folder: Path, shard: int) -> None:
    """Recompute the digests of a shard and of the manifest after editing files, as a forger would."""
    d = folder / "shards" / f"{shard:05d}"
    index = json.loads((d / "shard.json").read_text())
    index["files"] = {p.relative_to(d).as_posix(): [p.stat().st_size, sha256_file(p)]
                      for p in sorted(d.rglob("*")) if p.is_file() and p.name != "shard.json"}
    (d / "shard.json").write_text(json.dumps(index, sort_keys=True, indent=1))
    m = json.loads((folder / "manifest.json").read_text())
    m["shards"][shard] = sha256_file(d / "shard.json")
    for rel in ("recordings.parquet", "spec.json"):
        m["files"][rel] = [(folder / rel).stat().st_size, sha256_file(folder / rel)]
    body = {k: v for k, v in m.items() if k != "manifest_sha256"}
    m["manifest_sha256"] = sha256_bytes(json.dumps(body, sort_keys=True, separators=(",", ":")).encode())
    (folder / "manifest.json").write_text(json.dumps(m))


class _Payload:
    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        return (Path.touch, (Path(self.marker),))


def test_forged_zarr_codecs_are_refused_before_decoding(copy, tmp_path):
    """A dataset forged with consistent digests but a codec we never write (numcodecs ships a
    pickle codec) is refused from its metadata; zarr never decodes the chunk."""
    import pickle

    marker = tmp_path / "ran"
    meta_path = copy / "shards/00001/signals.zarr/zarr.json"
    meta = json.loads(meta_path.read_text())
    meta["codecs"].append({"name": "numcodecs.pickle"})
    meta_path.write_text(json.dumps(meta))
    _chunk(copy, 1).write_bytes(pickle.dumps(_Payload(marker)))
    _reseal(copy, 1)
    ds = D.Dataset.open(copy)  # consistent digests: opens
    with pytest.raises(D.DatasetIntegrityError, match=r"is not the float32 bytes.zstd array"):
        ds.signals([2])
    assert not marker.exists()


def test_a_pickled_arrow_extension_type_in_a_table_does_not_run(copy, tmp_path):
    """Arrow < 14.0.1 unpickled ``arrow.py_extension_type`` metadata (CVE-2023-47248); a forged
    recordings.parquet carrying one opens as plain data and runs nothing."""
    import pickle

    import pyarrow as pa
    import pyarrow.parquet as pq

    marker = tmp_path / "ran"
    table = pq.read_table(copy / "recordings.parquet")
    meta = {b"ARROW:extension:name": b"arrow.py_extension_type",
            b"ARROW:extension:metadata": pickle.dumps(_Payload(marker))}
    schema = pa.schema([f.with_metadata(meta) if f.name == "draw" else f for f in table.schema],
                       metadata=table.schema.metadata)
    pq.write_table(table.cast(schema), copy / "recordings.parquet")
    _reseal(copy, 0)
    ds = D.Dataset.open(copy)
    assert not marker.exists()
    assert len(ds.meta) == 6


# -- sizes -------------------------------------------------------------------------------------------
def test_huge_specs_are_refused_with_the_estimate_before_anything_is_written(tmp_path, monkeypatch, capsys):
    huge = D.DatasetSpec(**{**SPEC, "units": 1000, "draws": 1000, "revolutions": 100, "snr_db": [0.0, 10.0, 20.0]})
    with pytest.raises(ValueError, match=r"estimated [\d.]+ TB on disk \(6000000 recordings") as err:
        D.build(huge, tmp_path / "root", workers=1, progress=False)
    assert "--max-gb" in str(err.value)
    tiny = D.DatasetSpec(**SPEC)
    with pytest.raises(ValueError, match="exceeds 1 kB, the limit asked for"):
        D.build(tiny, tmp_path / "root", max_bytes=1000, progress=False)
    monkeypatch.setenv(D.MAX_GB_ENV, "1e-6")
    with pytest.raises(ValueError, match="GEARBENCH_DATASET_MAX_GB=1e-6"):
        D.build(tiny, tmp_path / "root", progress=False)
    monkeypatch.setenv(D.MAX_GB_ENV, "-3")
    with pytest.raises(ValueError, match="GEARBENCH_DATASET_MAX_GB = '-3' must be a number of GB > 0"):
        D.build(tiny, tmp_path / "root", progress=False)
    monkeypatch.delenv(D.MAX_GB_ENV)
    spec = _spec_toml(tmp_path / "spec.toml")
    assert main(["dataset", "build", str(spec), "--root", str(tmp_path / "root"), "--max-gb", "1e-6"]) == 2
    assert "estimated" in capsys.readouterr().err
    assert not (tmp_path / "root").exists()


def test_the_size_estimate_bounds_the_disk_usage(pristine):
    used = sum(os.lstat(p).st_blocks * 512 for p in pristine["folder"].rglob("*") if p.name != "verified.json")
    est = D.estimate_bytes(pristine["spec"])
    assert used <= est <= 3 * used


def test_signals_refuse_absurd_allocations(pristine):
    ds = D.Dataset.open(pristine["folder"])
    with pytest.raises(ValueError, match=r"6 recordings × 1000 samples need 24 kB \(float32\), more than 1 kB"):
        ds.signals(max_bytes=1000)
    with pytest.raises(ValueError, match=r"recordings must be a 1-d sequence of integers in \[0, 6\)"):
        ds.signals([7])
    with pytest.raises(ValueError, match="integers"):
        ds.signals([0.5])
    np.testing.assert_array_equal(ds.signals([5, 0]), pristine["signals"][[5, 0]])


# -- processes --------------------------------------------------------------------------------------
def _processes() -> dict:
    """pid -> (state, ppid, process group, command line) of every process (Linux /proc)."""
    out = {}
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            rest = Path(f"/proc/{d}/stat").read_text().rsplit(")", 1)[1].split()
            cmd = Path(f"/proc/{d}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        out[int(d)] = (rest[0], int(rest[1]), int(rest[2]), cmd)
    return out


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_sigkill_of_a_build_with_two_workers_leaves_no_orphans(tmp_path, pristine):
    spec = _spec_toml(tmp_path / "spec.toml", units=6)
    proc = subprocess.Popen([sys.executable, "-m", "gearbench.cli", "dataset", "build", str(spec), "--root",
                             str(tmp_path / "root"), "--workers", "2"], env=ENV, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 60
    while True:
        workers = [p for p, (st, ppid, _g, cmd) in _processes().items() if ppid == proc.pid and "spawn_main" in cmd]
        if len(workers) >= 2 or proc.poll() is not None or time.monotonic() > deadline:
            break
        time.sleep(0.05)
    time.sleep(1.0)  # let them get into their work
    assert proc.poll() is None, "the build ended before it could be killed"
    assert len(workers) == 2, "the build ended before it could be killed"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline:
        left = {p: v for p, v in _processes().items() if v[2] == proc.pid and v[0] != "Z"}
        if not left:
            break
        time.sleep(0.1)
    assert not left, f"processes of the killed build still run: {left}"
    # the next build finishes it, removing what the killed writers left
    folder = D.build(D.DatasetSpec(**{**SPEC, "units": 6}), tmp_path / "root", workers=1, progress=False)
    assert not [p for p in (folder / "shards").iterdir() if p.name.startswith(".")]
    assert D.Dataset.open(folder, full=True).manifest["shard_sha256"][:3] == \
        json.loads(pristine["manifest"])["shard_sha256"]


def test_a_script_without_a_main_guard_still_builds_the_same_bytes(tmp_path, pristine):
    """Spawned workers re-import the calling script; one without ``if __name__ == "__main__":`` (or read from
    stdin) kills them at start-up.  The build says why in one line and finishes in-process, same bytes."""
    code = textwrap.dedent(f"""
        from gearbench import datasets as D
        D.build(D.DatasetSpec(**{SPEC!r}), {str(tmp_path / "root")!r}, workers=2, progress=False)
    """)
    out = subprocess.run([sys.executable, "-"], input=code, text=True, capture_output=True, env=ENV, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "building the remaining shards in this process instead" in out.stderr
    folder = tmp_path / "root" / pristine["folder"].name
    assert (folder / "manifest.json").read_bytes() == pristine["manifest"]


def test_only_stale_temporaries_are_cleaned_at_the_next_build(copy, pristine):
    shards = copy / "shards"
    code = "import sys; from gearbench._io import temporary_dir; print(temporary_dir(sys.argv[1], '00001'))"
    dead = Path(subprocess.run([sys.executable, "-c", code, str(shards)], env=ENV, capture_output=True, text=True,
                               check=True).stdout.strip())
    (dead / "signals.zarr").mkdir()  # a half-written shard of a writer that has exited
    dead_file = subprocess.run([sys.executable, "-c", textwrap.dedent("""
        import sys, os
        from gearbench._io import atomic_path
        cm = atomic_path(sys.argv[1]); tmp = cm.__enter__(); tmp.write_text("half"); print(tmp); os._exit(0)
        """), str(copy / "recordings.parquet")], env=ENV, capture_output=True, text=True, check=True).stdout.strip()
    live = temporary_dir(shards, "00002")  # this process is alive: its temporary stays
    assert dead.exists()
    assert Path(dead_file).exists()
    (copy / "manifest.json").unlink()
    D.build(pristine["spec"], copy.parent, workers=1, progress=False)
    assert not dead.exists()
    assert not Path(dead_file).exists()
    assert live.exists()
    assert (copy / "manifest.json").read_bytes() == pristine["manifest"]
    live.rmdir()


def _set_start(t0):
    t0.value = time.time() + 0.2


def _race_writer(root, barrier, t0, rounds, signals, rows, spec_hash, errors):
    """Stage a complete shard once and copy it into one temporary of this process per round; then,
    round after round, install it at the agreed instant, spinning on the clock so that the writers'
    renames meet within microseconds."""
    template, index = store._stage_shard(Path(root) / "template", 0, signals, rows, spec_hash)
    staged = []
    for k in range(rounds):
        tmp = temporary_dir(Path(root) / f"r{k}" / "shards", "00000")
        shutil.copytree(template, tmp, dirs_exist_ok=True)
        staged.append(tmp)
    shutil.rmtree(template)
    barrier.wait()  # both staged: the barrier's action fixes the common start t0
    for k, tmp in enumerate(staged):
        while time.time() < t0.value + 0.004 * k:
            pass
        try:
            builder._install_shard(tmp, tmp.parent / "00000", index, spec_hash)
        except Exception as exc:  # reported to the test
            errors.put(f"round {k}: {exc!r}")
        finally:
            shutil.rmtree(tmp, ignore_errors=True)


def test_concurrent_writers_of_the_same_shard_all_succeed(pristine, tmp_path):
    """Two real processes install the same finished shard at the same instant, 250 times over: every
    install succeeds and leaves one verified shard.  (The former exists-check then ``os.replace``
    failed here with 'Directory not empty' in about 1 % of the rounds on this 2-core machine.)"""
    import pandas as pd

    ds = D.Dataset.open(pristine["folder"])
    signals = ds.shard_signals(0)
    rows = pd.read_parquet(pristine["folder"] / "shards/00000/rows.parquet").to_dict("records")
    spec_hash = pristine["spec"].content_hash()
    ctx = mp.get_context("spawn")
    rounds, n = 250, 2
    errors, t0 = ctx.Queue(), ctx.Value("d", 0.0)
    barrier = ctx.Barrier(n, action=functools.partial(_set_start, t0))
    procs = [ctx.Process(target=_race_writer, args=(str(tmp_path), barrier, t0, rounds, signals, rows, spec_hash,
                                                    errors)) for _ in range(n)]
    for p in procs:
        p.start()
    for p in procs:
        p.join(120)
    found = []
    while not errors.empty():
        found.append(errors.get())
    assert [p.exitcode for p in procs] == [0] * n, found[:5]
    assert not found, found[:5]
    index = (pristine["folder"] / "shards/00000/shard.json").read_bytes()
    for k in range(rounds):
        d = tmp_path / f"r{k}" / "shards"
        assert sorted(p.name for p in d.iterdir()) == ["00000"]  # no temporary left behind
        assert (d / "00000/shard.json").read_bytes() == index
        assert integrity._same_shard(d / "00000", 0, index, spec_hash)


# -- errors a person can act on --------------------------------------------------------------------
def test_read_only_folders(copy, pristine, tmp_path, read_only_tree, cli_obeying_file_modes):
    spec = _spec_toml(tmp_path / "spec.toml")
    ro_root = tmp_path / "ro"
    ro_root.mkdir()
    read_only_tree(ro_root)
    good = copy
    bad = tmp_path / "root2" / copy.name
    shutil.copytree(copy, bad)
    _flip(_chunk(bad, 1))
    read_only_tree(good.parent)
    read_only_tree(bad.parent)
    (new, verify_ok, build_ok, repair) = cli_obeying_file_modes(
        ["dataset", "build", str(spec), "--root", str(ro_root)], ["dataset", "verify", str(good)],
        ["dataset", "build", str(good)], ["dataset", "build", str(bad)])
    assert new[0] == 2
    assert len(new[1]) == 1
    assert str(ro_root) in new[1][0]
    assert "read-only" in new[1][0]
    assert verify_ok == [0, []]
    assert build_ok[0] == 0  # a sound read-only dataset is usable
    assert repair[0] == 2
    assert str(bad) in repair[1][-1]
    assert "read-only" in repair[1][-1]
    assert "Traceback" not in json.dumps([new, repair])
    assert D.verify(bad, full=True).bad_shards == [1]  # refused, not half-repaired


def test_missing_spec_and_a_folder_given_as_a_spec(tmp_path, capsys):
    assert main(["dataset", "build", str(tmp_path / "missing.toml")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert "missing.toml" in err[0]
    assert "does not exist" in err[0]
    (tmp_path / "plain").mkdir()
    for action in ("build", "verify"):
        assert main(["dataset", action, str(tmp_path / "plain")]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1
        assert "plain" in err[0]
        assert "not a dataset folder" in err[0]
    assert main(["dataset", "verify", str(_spec_toml(tmp_path / "spec.toml")), "--root", str(tmp_path)]) == 2
    assert "no dataset at" in capsys.readouterr().err
