"""An elite's lineage and a generation's family tree through the API, on SQLite and Postgres;
a run stored before selections were kept shows the same line."""

from __future__ import annotations

from sqlalchemy import update

from backend.models import Generation
from tests.backend.factories import evolve_into, make_client, tiny_config
from worker.evolution.selection import mutation_seed

API = "/api/v1"
ACROBOT = tiny_config(env={"id": "Acrobot-v1"}, max_generations=5, seed=3)


def _played(client, config: dict) -> int:
    run_id = client.post(f"{API}/runs", json={"config": config}).json()["id"]
    evolve_into(client.app.state.sessions, run_id)
    return run_id


def test_the_lineage_meets_every_mutation_of_the_elite_at_its_generation(database_url):
    with make_client(database_url) as client:
        run_id = _played(client, ACROBOT)
        body = client.get(f"{API}/runs/{run_id}/lineage").json()
        elite = client.get(f"{API}/runs/{run_id}/elites/latest").json()
        with client.app.state.sessions() as session:  # as a run stored before 0015 is
            session.execute(update(Generation).where(Generation.run_id == run_id)
                            .values(selection=None))
            session.commit()
        old = client.get(f"{API}/runs/{run_id}/lineage").json()
        family = client.get(f"{API}/runs/{run_id}/generations/2/family").json()
    mutations = elite["genome"]["mutations"]
    made = [s for s in body["steps"] if s["made_by"] == "mutation"]
    assert [[s["mutation"]["seed"], s["mutation"]["sigma"], s["mutation"]["target"]]
            for s in made] == mutations and len(mutations) >= 2
    for s in made:
        assert mutation_seed(ACROBOT["seed"], s["generation"], s["index"]) == \
            s["mutation"]["seed"]
    assert [s["generation"] for s in body["steps"]] == list(range(5))
    assert body["selection_stored"] is True and body["note"] is None
    assert old["selection_stored"] is False and "before their selection" in old["note"]
    assert [(s["generation"], s["index"], s["made_by"]) for s in old["steps"]] == [
        (s["generation"], s["index"], s["made_by"]) for s in body["steps"]]
    line = {s["generation"]: s["index"] for s in body["steps"]}
    assert family["line"] == {"parent": line[1], "child": line[2]}
    assert len(family["parents"]) == ACROBOT["truncation"]
    assert sum(p["children"] for p in family["parents"]) == ACROBOT["population_size"] - 1


def test_lineage_is_refused_where_there_is_none_naming_the_field(database_url):
    with make_client(database_url) as client:
        rs = _played(client, tiny_config(algorithm="rs", max_generations=2))
        fresh = client.post(f"{API}/runs", json={"config": tiny_config()}).json()["id"]
        ga = _played(client, tiny_config(max_generations=2))
        answers = {
            "rs": client.get(f"{API}/runs/{rs}/lineage"),
            "fresh": client.get(f"{API}/runs/{fresh}/lineage"),
            "missing": client.get(f"{API}/runs/9999/lineage"),
            "late": client.get(f"{API}/runs/{ga}/generations/5/family"),
            "first": client.get(f"{API}/runs/{ga}/generations/0/family"),
        }
    expected = {"rs": (409, "run_id"), "fresh": (409, "generation"),
                "missing": (404, "run_id"), "late": (404, "generation"),
                "first": (409, "generation")}
    for name, response in answers.items():
        assert (response.status_code, response.json()["detail"][0]["field"]) == \
            expected[name], (name, response.text)


def test_every_deep_ga_run_a_study_stored_before_lineage_existed_shows_its_lineage(tmp_path):
    """The classic study's committed database (written at migration 0010, long before
    selections were kept): upgraded, each of its Deep GA runs walks back to generation 0 along
    its elite's whole seed list."""
    import lzma
    import shutil
    from pathlib import Path

    from sqlalchemy import create_engine, select
    from sqlalchemy.orm import Session

    from backend import crud
    from backend.migrate import upgrade
    from backend.models import Run

    state = Path(__file__).resolve().parents[2] / "docs" / "results" / "classic-state.db.xz"
    path = tmp_path / "classic.db"
    with lzma.open(state) as source, path.open("wb") as target:
        shutil.copyfileobj(source, target)
    url = f"sqlite:///{path}"
    upgrade(url)
    engine = create_engine(url)
    walked = 0
    with Session(engine) as session:
        ids = session.scalars(select(Run.id).where(Run.algorithm == "ga")).all()
        for run_id in ids:
            body = crud.elite_lineage(session, run_id, None)
            made = [s for s in body["steps"] if s["made_by"] == "mutation"]
            assert [[s["mutation"]["seed"], s["mutation"]["sigma"], s["mutation"]["target"]]
                    for s in made] == body["genome"]["mutations"]
            assert body["selection_stored"] is False and body["steps"][-1]["elite"] is True
            walked += 1
    engine.dispose()
    assert walked >= 20
