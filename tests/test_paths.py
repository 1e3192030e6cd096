"""The cache folder and the package's own data: found without the current folder's help."""

from __future__ import annotations

from pathlib import Path

import pytest

from gearbench import paths


def test_cache_dir_follows_the_environment_variable(tmp_path, monkeypatch):
    monkeypatch.setenv(paths.CACHE_ENV, str(tmp_path / "c"))
    assert paths.cache_dir("datasets") == tmp_path / "c" / "datasets"


def test_cache_dir_defaults_to_the_user_cache_folder_not_the_current_one(tmp_path, monkeypatch):
    monkeypatch.delenv(paths.CACHE_ENV, raising=False)
    monkeypatch.chdir(tmp_path)
    root = paths.cache_dir()
    assert root.is_absolute()
    assert tmp_path not in root.parents
    assert root.name == "gearbench"


@pytest.mark.parametrize("value", ["", "  "])
def test_a_blank_or_nul_cache_variable_is_refused_by_name(monkeypatch, value):
    monkeypatch.setenv(paths.CACHE_ENV, value)
    with pytest.raises(ValueError, match=paths.CACHE_ENV):
        paths.cache_dir()


def test_a_missing_shipped_file_names_itself():
    with pytest.raises(FileNotFoundError, match=r"data/no/such\.json"):
        paths.shipped("no", "such.json")


def test_an_unknown_config_name_suggests_the_closest_builtin(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    names = paths.builtin_configs()
    if not names:
        pytest.skip("no built-in config shipped")
    name = next(iter(names))
    path, builtin = paths.resolve_config(name)
    assert builtin
    assert path.is_file()
    with pytest.raises(FileNotFoundError, match=f"did you mean {name!r}"):
        paths.resolve_config(name + "x")


def test_an_existing_file_wins_over_a_builtin_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "quick").write_text("[benchmark]\n")
    path, builtin = paths.resolve_config("quick")
    assert (path, builtin) == (tmp_path.joinpath("quick").relative_to(tmp_path), False)


# -- wired in: configs, datasets, feature banks, shipped files ------------------------------------------------------
def test_a_builtin_config_writes_under_the_cache_folder(tmp_path, monkeypatch):
    from gearbench.bench.config import load_config

    monkeypatch.setenv(paths.CACHE_ENV, str(tmp_path / "c"))
    monkeypatch.chdir(tmp_path)
    cfg = load_config("quick")
    assert cfg.results_dir == tmp_path / "c" / "results" / "quick"
    assert cfg.datasets_dir == tmp_path / "c" / "datasets"


def test_builtin_folders_fill_in_only_what_is_missing(tmp_path, monkeypatch):
    """The experiment scripts' --results / --datasets-root defaults: each given folder is kept, a missing one is
    the built-in config's, and the config is not read when both are given."""
    from gearbench.bench import config

    monkeypatch.setenv(paths.CACHE_ENV, str(tmp_path / "c"))
    assert config.builtin_folders("quick") == (tmp_path / "c" / "results" / "quick", tmp_path / "c" / "datasets")
    assert config.builtin_folders("quick", "r") == ("r", tmp_path / "c" / "datasets")
    assert config.builtin_folders("quick", None, "d") == (tmp_path / "c" / "results" / "quick", "d")
    monkeypatch.setattr(config, "load_config", lambda name: pytest.fail("read the config"))
    assert config.builtin_folders("no-such-config", "r", "d") == ("r", "d")


def test_a_user_configs_relative_folders_are_relative_to_its_file(tmp_path, monkeypatch):
    """Wherever the command runs, ``results`` of ``sub/c.toml`` is under ``sub``; without ``datasets_root`` the
    datasets go to the cache folder."""
    from gearbench.bench.config import load_config

    monkeypatch.setenv(paths.CACHE_ENV, str(tmp_path / "c"))
    (tmp_path / "sub").mkdir()
    (tmp_path / "elsewhere").mkdir()
    monkeypatch.chdir(tmp_path / "elsewhere")
    text = paths.builtin_configs()["quick"].read_text()
    cfg_file = tmp_path / "sub" / "c.toml"
    cfg_file.write_text(text)
    cfg = load_config(cfg_file)
    assert cfg.results_dir == tmp_path / "sub" / "results" / "quick"
    assert cfg.datasets_dir == tmp_path / "sub" / "datasets"
    assert 'datasets_root = "datasets"\n' in text
    cfg_file.write_text(text.replace('datasets_root = "datasets"\n', ""))
    assert load_config(cfg_file).datasets_dir == tmp_path / "c" / "datasets"
    assert not any((tmp_path / "elsewhere").iterdir())


def test_an_unknown_config_name_is_one_line_with_a_suggestion(tmp_path, monkeypatch, capsys):
    from gearbench.cli import main

    monkeypatch.chdir(tmp_path)
    assert main(["run", "quik"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "did you mean 'quick'?" in err
    assert not any(tmp_path.iterdir())


def test_a_dataset_is_built_under_the_cache_folder_by_default(tmp_path, monkeypatch):
    from gearbench.bench.config import load_config
    from gearbench.datasets import builder

    monkeypatch.setenv(paths.CACHE_ENV, str(tmp_path / "c"))
    seen = []
    monkeypatch.setattr(builder, "_build", lambda spec, folder, *a: seen.append(folder) or folder)
    spec = load_config("quick").datasets["quick"]
    builder.build(spec)
    assert seen == [tmp_path / "c" / "datasets" / spec.folder_name]


def test_the_first_bank_is_built_into_the_cache_folder_and_says_so(tmp_path, monkeypatch, caplog):
    """A bank that is neither shipped nor cached: built into ``<cache>/envs`` (not ``./cache/envs``), announced at
    WARNING level (what is built and where), and read from there afterwards."""
    import logging

    from gearbench.envs import measurement
    from gearbench.envs.gear_inspection import GearInspectionEnv
    from tests.test_envs import tiny

    monkeypatch.setenv(paths.CACHE_ENV, str(tmp_path / "c"))
    monkeypatch.setattr(measurement, "_BANKS", {})
    monkeypatch.chdir(tmp_path)
    kw = tiny(tmp_path)
    del kw["cache_dir"]
    with caplog.at_level(logging.WARNING, logger="gearbench.envs.measurement"):
        env = GearInspectionEnv(**kw)
    banks = list((tmp_path / "c" / "envs").glob("featurebank-*.npz"))
    assert banks == [env.bank.path]
    assert env.cache_dir == tmp_path / "c" / "envs"
    built = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
    assert len(built) == 1
    assert f"building feature bank {env.bank.key}: 5 simulations" in built[0]
    assert str(tmp_path / "c" / "envs") in built[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c"]  # nothing in the working folder
    caplog.clear()
    monkeypatch.setattr(measurement, "_BANKS", {})
    with caplog.at_level(logging.WARNING, logger="gearbench.envs.measurement"):
        again = GearInspectionEnv(**kw)
    assert again.bank.path == env.bank.path
    assert not caplog.records  # read from the cache: nothing built, nothing said


def test_shipped_files_are_read_from_the_package_not_the_working_folder(tmp_path, monkeypatch):
    import gearbench
    from gearbench.envs import cli as env_cli
    from gearbench.envs import measurement
    from gearbench.fem import reference

    monkeypatch.chdir(tmp_path)
    package = Path(gearbench.__file__).parent
    assert package / "data" / "fem" == reference.DATA_DIR
    assert reference.load("set_A")["inputs"]
    assert package / "data" / "featurebanks" == measurement.SHIPPED_BANKS
    assert any(measurement.SHIPPED_BANKS.glob("featurebank-*.npz"))
    assert Path(env_cli.SHIPPED_MODEL).is_file()
    assert Path(env_cli.SHIPPED_MODEL).parent == paths.shipped("models")
    assert set(paths.builtin_configs()) >= {"quick", "leaderboard"}


def test_no_module_finds_files_through_the_source_tree():
    """The package finds its files through importlib.resources (gearbench.paths) and the cache folder, never
    relative to the repository root (``parents[2] / "data"``) or a working-folder default like "cache/..."."""
    import re

    import gearbench

    allowed: set = set()
    bad = []
    for py in Path(gearbench.__file__).parent.rglob("*.py"):
        text = py.read_text()
        if re.search(r"parents\[\d\]\s*/\s*[\"'](data|experiments)[\"']", text):
            bad.append(f"{py.name}: parents[...] / data")
        if py.name not in allowed and re.search(r"=\s*[\"']cache/", text):
            bad.append(f"{py.name}: a 'cache/...' default")
    assert not bad, bad
