"""Homes that remember, from Python: ``arrange(..., home=, store=)``, ``Placer.home``,
``Placer.correct`` and ``Placer.forget``, each test with a store of its own (tmp_path),
against the CLI's ``arrange --home`` where they overlap. test_consor.py checks the
returned keys against the stub's TypedDicts."""

import copy
import json
import os
import re
import threading

import pytest

import consor
from test_consor import PUBLISHED, cli

HOME = "kitchen-robot-1"
# The door shelf holds drinks and sauces, the fridge shelf dairy: told apart only by
# what the receptacles hold.
DAY_1 = {
    "scene": {
        "pantry": ["rice", "canned tomatoes", "black beans"],
        "fridge shelf": ["Greek yogurt", "cheddar cheese"],
        "door shelf": ["oat milk", "orange juice", "ketchup"],
        "top drawer": ["fork", "soup spoon"],
        "table": ["teaspoon", "lentils"],
    }
}


def emptied(scene, receptacle, table):
    """`scene` with `receptacle` in view but empty and `table` on the table."""
    out = copy.deepcopy(scene)
    out["scene"][receptacle] = []
    out["scene"]["table"] = list(table)
    return out


# Day 2: the door shelf is empty (its things are out), new drinks are on the table.
DAY_2 = emptied(DAY_1, "door shelf", ["almond milk", "apple juice", "butter knife"])


@pytest.fixture(scope="module")
def placer():
    return consor.Placer()


def receptacle(view, name):
    (found,) = [r for r in view["receptacles"] if r["name"] == name]
    return found


def test_an_emptied_receptacle_still_places_from_memory(placer, tmp_path):
    store = tmp_path / "homes.sqlite"
    first = placer.arrange(DAY_1, home=HOME, store=store)
    assert first["home"] == {"name": HOME, "recalled": 0, "overridden": 0, "evicted": 0}
    assert store.is_file()
    second = placer.arrange(DAY_2, home=HOME, store=store)
    assert second["home"]["name"] == HOME
    assert second["home"]["recalled"] > 0
    placed = {p["object"]: p for p in second["placements"]}
    # the door shelf's remembered drinks draw the new ones to it
    for drink in ("almond milk", "apple juice"):
        assert placed[drink]["container"] == "door shelf", placed[drink]
        assert placed[drink]["remembered"].startswith("remembered: the door shelf held the ")
    assert any("remembered" in p for p in second["placements"])
    # without the home, the empty door shelf draws nothing
    forgetful = placer.arrange(DAY_2)
    assert "home" not in forgetful
    assert all("remembered" not in p for p in forgetful["placements"])
    assert all(p["container"] != "door shelf" for p in forgetful["placements"])


def same(got, expected):
    """`got` is `expected` but for floats within 1e-6: a memory's age counts, in
    seconds, and the CLI's second day comes a second or two after its first."""
    if isinstance(expected, float):
        return got == pytest.approx(expected, rel=1e-6, abs=1e-9)
    if isinstance(expected, dict):
        return list(got) == list(expected) and all(same(got[k], v) for k, v in expected.items())
    if isinstance(expected, list):
        return len(got) == len(expected) and all(map(same, got, expected))
    return type(got) is type(expected) and got == expected


def test_arrange_for_a_home_equals_the_cli(placer, tmp_path):
    # the same two days, in a store each: the CLI's and Python's answers are one
    days = [tmp_path / "day1.json", tmp_path / "day2.json"]
    for path, scene in zip(days, (DAY_1, DAY_2)):
        path.write_text(json.dumps(scene), encoding="utf-8")
    for path, scene in zip(days, (DAY_1, DAY_2)):
        expected = json.loads(
            cli("arrange", "--json", "--home", HOME, "--store", tmp_path / "cli.sqlite", path)
        )
        got = placer.arrange(scene, home=HOME, store=tmp_path / "python.sqlite")
        assert same(got, expected), (got, expected)
    assert got["home"]["recalled"] > 0


def test_module_arrange_takes_a_home_and_a_path_like_store(placer, tmp_path):
    store = tmp_path / "nested" / "folder" / "homes.sqlite"  # its folder is made
    consor.arrange(DAY_1, home=HOME, store=store)
    # str and os.PathLike name the same file; so does a Placer of its own
    again = consor.arrange(DAY_2, home=HOME, store=str(store))
    assert again["home"]["recalled"] > 0
    assert placer.home(HOME, store=store)["name"] == HOME
    assert consor.Placer().home(HOME, store=os.fspath(store))["name"] == HOME


def test_the_default_store_is_under_consor_data(placer, tmp_path, monkeypatch):
    monkeypatch.setenv("CONSOR_DATA", str(tmp_path / "data"))
    placer.arrange(DAY_1, home=HOME)
    assert (tmp_path / "data" / "homes.sqlite").is_file()
    assert placer.home(HOME)["name"] == HOME
    assert placer.home(HOME, store=tmp_path / "data" / "homes.sqlite")["name"] == HOME


def test_correct_shows_the_object_as_corrected(placer, tmp_path):
    store = tmp_path / "homes.sqlite"
    placer.arrange(DAY_1, home=HOME, store=store)
    updated = placer.correct(HOME, {"oat milk": "fridge shelf", "teaspoon": "cup"}, store=store)
    assert updated == {"home": HOME, "changed": updated["changed"], "evicted": 0}
    assert updated["changed"] >= 2
    view = placer.home(HOME, store=store)
    fridge = {o["object"]: o for o in receptacle(view, "fridge shelf")["objects"]}
    assert fridge["oat milk"]["source"] == "corrected"
    assert fridge["oat milk"]["probability"] is None
    # moved: no longer remembered in the door shelf
    door = [o["object"] for o in receptacle(view, "door shelf")["objects"]]
    assert "oat milk" not in door
    # a receptacle only a correction named: remembered, never seen
    cup = receptacle(view, "cup")
    assert cup["last_seen"] is None
    assert [(o["object"], o["source"]) for o in cup["objects"]] == [("teaspoon", "corrected")]
    # the next arrangement rests on the correction: the oat milk is out, the fridge
    # shelf empty
    later = emptied(DAY_1, "fridge shelf", ["oat milk"])
    later["scene"]["door shelf"] = ["orange juice", "ketchup"]
    later = placer.arrange(later, home=HOME, store=store)
    (oat,) = later["placements"]
    assert oat["container"] == "fridge shelf"
    assert oat["remembered"].startswith("remembered: a person said the oat milk goes in")


def test_correct_refuses_bad_corrections(placer, tmp_path):
    store = tmp_path / "homes.sqlite"
    for bad, words in (
        ({}, "no corrections given"),
        ({"oat milk": 3}, "corrections: "),
        (["oat milk", "door shelf"], "corrections: "),
        ({"oat milk": "  "}, "receptacle name"),
        ({"": "door shelf"}, "object name"),
    ):
        with pytest.raises(consor.ConsorError, match=words) as caught:
            placer.correct(HOME, bad, store=store)
        assert type(caught.value) is consor.ConsorError, bad
    with pytest.raises(consor.HomeNotFoundError):
        placer.home(HOME, store=store)  # nothing was written


def test_forget_an_object_a_receptacle_then_the_home(placer, tmp_path):
    store = tmp_path / "homes.sqlite"
    placer.arrange(DAY_1, home=HOME, store=store)
    assert placer.forget(HOME, object="ketchup", store=store) == {
        "home": HOME, "forgot": "object", "name": "ketchup", "removed": 1,
    }
    view = placer.home(HOME, store=store)
    remembered = [o["object"] for r in view["receptacles"] for o in r["objects"]]
    assert "ketchup" not in remembered and "oat milk" in remembered
    held = len(receptacle(view, "pantry")["objects"])
    assert placer.forget(HOME, receptacle="pantry", store=store) == {
        "home": HOME, "forgot": "receptacle", "name": "pantry", "removed": held,
    }
    view = placer.home(HOME, store=store)
    assert "pantry" not in [r["name"] for r in view["receptacles"]]
    left = sum(len(r["objects"]) for r in view["receptacles"])
    assert placer.forget(HOME, store=store) == {
        "home": HOME, "forgot": "home", "name": None, "removed": left,
    }
    with pytest.raises(consor.HomeNotFoundError) as caught:
        placer.home(HOME, store=store)
    assert str(caught.value) == f"no home is called {HOME}"
    with pytest.raises(consor.HomeNotFoundError):
        placer.forget(HOME, store=store)
    # forgotten, the home places as if new
    fresh = placer.arrange(DAY_2, home=HOME, store=store)
    assert fresh["home"]["recalled"] == 0


def test_forget_refuses_both_a_receptacle_and_an_object(placer, tmp_path):
    store = tmp_path / "homes.sqlite"
    placer.arrange(DAY_1, home=HOME, store=store)
    with pytest.raises(consor.ConsorError, match="not both") as caught:
        placer.forget(HOME, receptacle="pantry", object="rice", store=store)
    assert type(caught.value) is consor.ConsorError
    assert placer.home(HOME, store=store)["receptacles"]  # nothing forgotten


def objects_of(view):
    return {o["object"] for r in view["receptacles"] for o in r["objects"]}


def test_two_homes_in_one_store_never_see_each_others_memories(placer, tmp_path):
    shared = tmp_path / "homes.sqlite"
    office = {
        "scene": {
            "drawer": ["stapler", "pens"],
            "door shelf": ["printer paper"],
            "table": ["paper clips"],
        }
    }
    # flat-a and flat-b in one store, each also alone in a store of its own: the same
    # answers (both have a "door shelf": one of drinks, one of paper)
    days = {
        "flat-a": [DAY_1, DAY_2],
        "flat-b": [office, emptied(office, "door shelf", ["almond milk", "envelopes"])],
    }
    for day in range(2):
        for home, scenes in days.items():
            together = placer.arrange(scenes[day], home=home, store=shared)
            alone = placer.arrange(scenes[day], home=home, store=tmp_path / f"{home}.sqlite")
            assert same(together, alone), (home, day)
    assert together["home"]["recalled"] > 0
    assert all("oat milk" not in p.get("remembered", "") for p in together["placements"])
    view_a, view_b = placer.home("flat-a", store=shared), placer.home("flat-b", store=shared)
    assert "printer paper" not in objects_of(view_a) and "oat milk" in objects_of(view_a)
    assert "oat milk" not in objects_of(view_b) and "printer paper" in objects_of(view_b)
    # a correction of flat-a's stapler leaves flat-b's where it was seen
    placer.correct("flat-a", {"stapler": "pantry"}, store=shared)
    drawer = receptacle(placer.home("flat-b", store=shared), "drawer")
    assert ("stapler", "seen") in {(o["object"], o["source"]) for o in drawer["objects"]}
    # forgetting flat-b leaves flat-a
    placer.forget("flat-b", store=shared)
    assert objects_of(placer.home("flat-a", store=shared)) >= {"oat milk", "stapler"}
    with pytest.raises(consor.HomeNotFoundError):
        placer.home("flat-b", store=shared)
    # a home of the same name in another store is another home
    with pytest.raises(consor.HomeNotFoundError):
        placer.home("flat-a", store=tmp_path / "other.sqlite")


def test_threads_arranging_homes_at_once_keep_them_apart(placer, tmp_path):
    store = tmp_path / "homes.sqlite"
    errors = []

    def work(i):
        try:
            for _ in range(3):
                placer.arrange(DAY_1, home=f"home-{i}", store=store)
        except Exception as e:  # reported below, with the thread
            errors.append((i, e))

    threads = [threading.Thread(target=work, args=(i,)) for i in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors
    for i in range(6):
        assert placer.home(f"home-{i}", store=store)["name"] == f"home-{i}"


def test_a_bad_home_name_is_an_input_error_with_the_cli_message(placer, tmp_path):
    store = tmp_path / "homes.sqlite"
    scene = tmp_path / "scene.json"
    scene.write_text(json.dumps(DAY_1), encoding="utf-8")
    for bad in ("kitchen/robot", "", ".hidden", "k" * 65):
        code, stderr = cli("arrange", "--home", bad, "--store", store, scene, ok=False)
        assert code == 2, stderr
        calls = (
            lambda: placer.arrange(DAY_1, home=bad, store=store),
            lambda: consor.arrange(DAY_1, home=bad, store=store),
            lambda: placer.home(bad, store=store),
            lambda: placer.correct(bad, {"rice": "pantry"}, store=store),
            lambda: placer.forget(bad, store=store),
        )
        for call in calls:
            with pytest.raises(consor.ConsorError) as caught:
                call()
            # the class that ConsorError's other input faults (ask_below) raise
            assert type(caught.value) is consor.ConsorError
            assert stderr == f"error: {caught.value}"
    assert not store.exists()  # refused before the store was opened


def test_other_home_faults_are_consor_errors(tmp_path):
    store = tmp_path / "homes.sqlite"
    with pytest.raises(consor.ConsorError, match="give home= with store="):
        consor.Placer().arrange(DAY_1, store=store)
    with pytest.raises(consor.ConsorError, match="consor-evidence only"):
        consor.Placer("consor-open").arrange(DAY_1, home=HOME, store=store)
    published = PUBLISHED.read_text(encoding="utf-8")
    with pytest.raises(consor.ConsorError, match="name the receptacles"):
        consor.Placer().arrange(published, home=HOME, store=store)
    folder = tmp_path / "a-folder"
    folder.mkdir()
    with pytest.raises(consor.ConsorError, match=re.escape(str(folder))):
        consor.Placer().arrange(DAY_1, home=HOME, store=folder)
    with pytest.raises(consor.ConsorError, match="empty"):
        consor.Placer().home(HOME, store="")


def test_a_store_url_of_another_scheme_or_unreachable_is_refused(tmp_path, monkeypatch):
    # store= takes a PostgreSQL URL as well as a path; no file is ever made of a URL,
    # and its password is never shown (crates/cli/tests/servers.rs runs real servers).
    monkeypatch.chdir(tmp_path)
    with pytest.raises(consor.ConsorError, match="scheme") as caught:
        consor.Placer().home(HOME, store="mysql://root:SECRET-9@db/homes")
    assert "SECRET-9" not in str(caught.value)
    with pytest.raises(consor.ConsorError, match="unavailable") as caught:
        consor.Placer().home(HOME, store="postgres://consor:SECRET-9@127.0.0.1:1/homes")
    assert "SECRET-9" not in str(caught.value)
    assert "***" in str(caught.value)
    assert list(tmp_path.iterdir()) == []


def postgres_url():
    """The throwaway PostgreSQL database scripts/test-python starts; a skip without one
    outside CI (a failure under CI)."""
    url = os.environ.get("CONSOR_TEST_POSTGRES_URL")
    if not url:
        if os.environ.get("CI"):
            pytest.fail("CI is set and CONSOR_TEST_POSTGRES_URL is not: no PostgreSQL")
        pytest.skip("no CONSOR_TEST_POSTGRES_URL (scripts/test-python starts PostgreSQL)")
    return url


def test_a_postgresql_store_is_one_with_the_clis(placer):
    url = postgres_url()
    home = "python-on-postgres"
    placer.arrange(DAY_1, home=home, store=url)
    placer.correct(home, {"oat milk": "fridge shelf"}, store=url)
    view = placer.home(home, store=url)
    fridge = {o["object"]: o for o in receptacle(view, "fridge shelf")["objects"]}
    assert fridge["oat milk"]["source"] == "corrected"
    # the CLI, another process, reads the same home from the same database
    shown = json.loads(cli("home", "show", home, "--json", "--store", url))
    assert shown == view
    # and what the CLI corrects, Python's next arrangement rests on
    cli("home", "correct", home, "oat milk", "door shelf", "--store", url)
    later = emptied(DAY_1, "door shelf", ["oat milk"])
    (oat,) = placer.arrange(later, home=home, store=url)["placements"]
    assert oat["container"] == "door shelf"
    assert "SECRET" not in json.dumps(view)
    placer.forget(home, store=url)
