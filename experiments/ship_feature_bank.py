"""Build the feature bank of the default environments (noise seed 0) and write it to gearbench/data/featurebanks/.

    python experiments/ship_feature_bank.py

The file is what :meth:`gearbench.envs.measurement.FeatureBank.get` finds in ``SHIPPED_BANKS`` before its
cache folder (the same bank as ``gymnasium.make("gearbench/GearInspection-v0")`` and
``gearbench/GearFleet-v0`` with their defaults); run it after a change of ``SIMULATOR_VERSION``,
``FEATURES_VERSION`` or the default measurement, and commit the new file (the stale one is then ignored).
"""

from __future__ import annotations

import logging
import time

from gearbench.envs.fleet import FleetModel
from gearbench.envs.measurement import _BANKS, SHIPPED_BANKS

log = logging.getLogger("ship_feature_bank")


def main() -> int:
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    t0 = time.perf_counter()
    bank = FleetModel(bank_seed=0, cache_dir=None, progress=True).bank
    path = SHIPPED_BANKS / f"featurebank-{bank.key}.npz"
    if bank.path is not None and bank.path.resolve() == path.resolve():
        log.info("%s is already the current bank", path)
        return 0
    path.parent.mkdir(parents=True, exist_ok=True)
    bank.save(path)
    _BANKS.clear()
    log.info("wrote %s (%.0f s)", path, time.perf_counter() - t0)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
