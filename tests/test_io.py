import pytest

from gearbench._io import atomic_path, write_json


def _interrupted_write(target):
    with atomic_path(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("interrupted")


def test_atomic_write_leaves_target_untouched_on_error(tmp_path):
    target = tmp_path / "sub" / "out.json"
    write_json(target, {"a": 1})
    with pytest.raises(RuntimeError, match="interrupted"):
        _interrupted_write(target)
    assert target.read_text() == '{"a": 1}'
    assert sorted(p.name for p in target.parent.iterdir()) == ["out.json"]  # no temporary left
