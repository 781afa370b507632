"""The sweep study's plan is the sweep it submits: the request passes the API's own checks and
expands to the points and runs the plan names, and its main effects are tested as planned."""

from __future__ import annotations

import sweep_study

from tests.backend.factories import make_client


def test_the_studys_sweep_is_the_one_its_plan_describes(tmp_path):
    with make_client(f"sqlite:///{tmp_path / 'hne.db'}") as client:
        checked = client.post("/api/v1/sweeps-check", json=sweep_study.request())
    assert checked.status_code == 200, checked.text
    body = checked.json()
    assert body["estimate"]["points"] == 27 and body["estimate"]["runs"] == 81
    assert {tuple(p["values"].values()) for p in body["points"]} == {
        (h, z, d) for h in sweep_study.FIELDS["hyper.sigma_h"]
        for z in sweep_study.FIELDS["hyper.sigma_z"] for d in sweep_study.FIELDS["hyper.z_dim"]}
    plan = sweep_study.plan_text()
    assert "27 points × 3 seeds (0, 1, 2) = 81 runs" in plan
    assert f"`{sweep_study.PRIMARY}`'s highest level against its lowest" in plan


def test_the_main_effects_pool_every_point_at_a_fields_lowest_and_highest_level():
    points = []
    for i, (h, z, d) in enumerate((h, z, d) for h in sweep_study.FIELDS["hyper.sigma_h"]
                                  for z in sweep_study.FIELDS["hyper.sigma_z"]
                                  for d in sweep_study.FIELDS["hyper.z_dim"]):
        score = 100.0 * (z == sweep_study.FIELDS["hyper.sigma_z"][-1])
        points.append({"index": i, "values": {"hyper.sigma_h": h, "hyper.sigma_z": z,
                                              "hyper.z_dim": d},
                       "runs": [{"score": score + s} for s in (0.0, 1.0, 2.0)]})
    rows, verdict = sweep_study._main_effects({"points": points})
    primary = next(r for r in rows if "primary" in str(r[0]))
    assert primary[2:5] == [27, 27, "100.0"]
    assert "a difference at α = 0.05" in verdict
