"""GearInspectionEnv's four parameter groups: validated on construction, the same env as the flat keywords."""

from __future__ import annotations

import pytest

pytest.importorskip("gymnasium")

from gearbench.envs.config import BankSettings, Costs, Observation, OperatingPoints, split_flat
from gearbench.envs.gear_inspection import GearInspectionEnv
from gearbench.envs.measurement import MeasurementSettings


def test_groups_and_flat_keywords_build_the_same_environment():
    flat = GearInspectionEnv(progress=False, cache_dir=None, cost_failure=20.0, peak_factor=2.0, pod_beta=0.4)
    grouped = GearInspectionEnv(costs=Costs(cost_failure=20.0), operating=OperatingPoints(peak_factor=2.0),
                                observation=Observation(pod_beta=0.4),
                                bank=BankSettings(progress=False, cache_dir=None))
    assert flat.parameters() == grouped.parameters()
    assert grouped.cost_failure == 20.0
    assert grouped.config["costs"] == Costs(cost_failure=20.0)
    assert grouped.bank.key == "7cacb0151777dc26"   # the shipped bank: the measurement is the default one


def test_measurement_dict_or_object():
    assert Observation(measurement={"snr_db": 15.0}).measurement == MeasurementSettings(snr_db=15.0)
    assert Observation().measurement == MeasurementSettings()
    with pytest.raises(TypeError, match="measurement must be"):
        Observation(measurement=3)


@pytest.mark.parametrize(("make", "exc", "match"), [
    (lambda: Costs(cost_failure=-1.0), ValueError, r"cost_failure = -1.0 is outside the allowed range \[0, inf\)"),
    (lambda: OperatingPoints(op_change_prob=1.5), ValueError, "op_change_prob = 1.5"),
    (lambda: OperatingPoints(peak_fraction=1.0), ValueError, "peak_fraction"),
    (lambda: OperatingPoints(speeds_rpm=2400.0), TypeError, "speeds_rpm"),
    (lambda: Observation(features="raw_rms"), TypeError, "not one string"),
    (lambda: Observation(features=()), ValueError, "at least one feature"),
    (lambda: Observation(pod_a50=0.0), ValueError, "pod_a50"),
    (lambda: BankSettings(n_depths=1), ValueError, "n_depths"),
    (lambda: BankSettings(bank_interpolation="cubic"), ValueError, "bank_interpolation"),
])
def test_groups_reject_bad_values(make, exc, match):
    with pytest.raises(exc, match=match):
        make()


def test_unknown_and_doubled_keywords():
    with pytest.raises(TypeError, match="'cost_falure'; did you mean 'cost_failure'"):
        split_flat({"cost_falure": 1.0}, {})
    with pytest.raises(TypeError, match="both as keywords and inside costs"):
        split_flat({"cost_failure": 1.0}, {"costs": Costs()})
    with pytest.raises(TypeError, match="costs must be a Costs"):
        split_flat({}, {"costs": {"cost_failure": 1.0}})
