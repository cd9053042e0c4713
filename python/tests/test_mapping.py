"""The mapping agent from Python (`usanet._native.rollout_mapping`): a bad config names its
field through the error tree; one short episode reports success, contacts and map quality."""

import json

import pytest

import usanet
from usanet import _native


def test_a_bad_config_value_raises_a_usanet_error_naming_the_field():
    with pytest.raises(usanet.UsanetError, match="explorer.clearance_m"):
        _native.rollout_mapping(
            str(usanet.spec_path("LangNavHouses-v0")),
            episodes=1,
            config_json=json.dumps({"explorer": {"clearance_m": -1}}),
        )


def test_one_episode_reports_success_contacts_and_map_quality():
    report = json.loads(
        _native.rollout_mapping(
            str(usanet.spec_path("LangNavHouses-v0")), episodes=1, seed=33007, split="val"
        )
    )
    row = report["episodes"][0]["row"]
    assert report["rollout"]["policy"] == "mapping"
    assert row["collisions"] == 0
    assert 0.0 <= report["episodes"][0]["quality"]["navigable_iou"] <= 1.0
    assert report["ms_per_step"] > 0
