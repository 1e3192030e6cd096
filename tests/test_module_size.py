"""No hand-written module over 600 lines (the generated right-hand sides are exempt: ``_generated*.py``)."""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LIMIT = 600


def test_no_hand_written_module_over_600_lines():
    sizes = {}
    for folder in ("gearbench", "baselines", "experiments", "tests"):
        for path in (ROOT / folder).rglob("*.py"):
            if path.name.startswith("_generated"):
                assert "generated" in path.read_text()[:2000].lower(), f"{path} is named generated but does not say so"
                continue
            sizes[path.relative_to(ROOT).as_posix()] = len(path.read_text().splitlines())
    assert len(sizes) > 100
    assert {p: n for p, n in sizes.items() if n > LIMIT} == {}
