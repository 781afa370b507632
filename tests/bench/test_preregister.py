"""The preregistered parity study: its plan is sized from the earlier study's runs alone, its
seeds are fresh, and its primary analysis declares parity only through the Holm-adjusted TOST
of the plan's two contrasts."""

from __future__ import annotations

import numpy as np
import preregister
from study import PARITY, group_name

from backend.comparison import final_score_table
from backend.power import equivalence_power


def test_the_plan_is_sized_by_power_at_the_earlier_spread_and_capped():
    sizing = preregister.sizing()
    assert sizing["seeds"] == min(sizing["needed"] or preregister.SEED_CAP,
                                  preregister.SEED_CAP)
    assert sizing["power"] == equivalence_power(sizing["seeds"], sizing["pooled_sd"],
                                                preregister.MARGIN)
    text = preregister.plan_text()
    last = preregister.FIRST_SEED + preregister.SEEDS - 1
    assert f"{preregister.FIRST_SEED}–{last}" in text and "±27.2" in text


def test_the_parity_studies_use_only_fresh_seeds_and_the_preregistered_margin():
    primary, *others = PARITY
    assert primary.margin_points == preregister.MARGIN and primary.preregistered
    assert set(primary.methods) == {"DNE", "HNE-absolute", "HNE-policy"}
    for study in [primary, *others[:2]]:  # the earlier LunarLander and box2d studies: 0-4
        seeds = {s for _, wave in study.method_waves for s in wave}
        assert min(seeds) >= preregister.FIRST_SEED, study.name


def _pairs(dne, absolute, policy):
    study = PARITY[0]
    finals = {group_name(study, "DNE"): dne, group_name(study, "HNE-absolute"): absolute,
              group_name(study, "HNE-policy"): policy}
    return final_score_table(finals, margin=preregister.MARGIN)["pairs"]


def _analysis(dne, absolute, policy):
    return preregister.primary(_pairs(dne, absolute, policy),
                               lambda m: group_name(PARITY[0], m))


def test_the_primary_analysis_declares_parity_through_the_adjusted_tost_only():
    rng = np.random.default_rng(3)
    dne = list(140 + rng.normal(0, 10, 25))
    assert "at parity with DNE" in _analysis(dne, list(20 + rng.normal(0, 10, 25)),
                                             list(141 + rng.normal(0, 10, 25)))
    refused = _analysis(dne, list(20 + rng.normal(0, 10, 25)), list(60 + rng.normal(0, 10, 25)))
    assert "is not at parity" in refused
    wide = _analysis(dne, list(20 + rng.normal(0, 100, 25)), list(130 + rng.normal(0, 120, 25)))
    assert "neither shown nor refused" in wide


def test_the_primary_analysis_waits_for_every_arm():
    study = PARITY[0]
    pairs = final_score_table({group_name(study, "DNE"): [1.0, 2.0],
                               group_name(study, "HNE-policy"): [1.0, 3.0]})["pairs"]
    assert "waits" in preregister.primary(pairs, lambda m: group_name(study, m))


def test_fewer_seeds_than_planned_give_an_interim_table_and_no_conclusion():
    rng = np.random.default_rng(3)
    dne = list(140 + rng.normal(0, 10, 10))
    interim = _analysis(dne, list(20 + rng.normal(0, 10, 10)), list(141 + rng.normal(0, 10, 10)))
    assert interim.startswith("**Interim") and "parity" not in interim
