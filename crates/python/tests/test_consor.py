"""The consor wheel, installed, against the consor CLI built from the same sources.

Run by scripts/test-python, which builds the wheel, installs it into a fresh venv and
runs this suite there with no Rust toolchain on PATH; CONSOR_CLI names the CLI binary
whose answers the package must equal.
"""

import ast
import copy
import inspect
import json
import os
import pathlib
import re
import shutil
import subprocess
import sys
import threading

import pytest

import consor

REPO = pathlib.Path(__file__).resolve().parents[3]
EXAMPLES = REPO / "examples"
KITCHEN = EXAMPLES / "free-text-kitchen.json"
OFFICE = EXAMPLES / "free-text-office.json"
PUBLISHED = EXAMPLES / "kitchen.json"


def cli_path():
    path = os.environ.get("CONSOR_CLI")
    assert path, "CONSOR_CLI must name the consor binary (scripts/test-python sets it)"
    assert os.access(path, os.X_OK), f"CONSOR_CLI={path} is not an executable"
    return path


def cli(*args, stdin=None, ok=True):
    """Runs the consor CLI; its stdout, or (exit code, stderr) when ok is False."""
    run = subprocess.run(
        [cli_path(), *map(str, args)],
        input=stdin,
        capture_output=True,
        text=True,
        timeout=300,
    )
    if ok:
        assert run.returncode == 0, run.stderr
        return run.stdout
    return run.returncode, run.stderr.strip()


@pytest.fixture(scope="module")
def placer():
    return consor.Placer()


# --- what is installed ---------------------------------------------------------


def test_version_is_the_crates_version():
    cargo = (REPO / "Cargo.toml").read_text(encoding="utf-8")
    workspace = cargo[cargo.index("[workspace.package]") :]
    version = re.search(r'^version = "([^"]+)"', workspace, re.M).group(1)
    assert consor.__version__ == version


def test_runs_from_the_installed_wheel_without_rust():
    # The suite runs in a venv of its own, with no cargo or rustc to build anything.
    assert shutil.which("cargo") is None and shutil.which("rustc") is None
    installed = pathlib.Path(consor.__file__).resolve()
    assert "site-packages" in installed.parts, installed
    assert REPO / "crates" / "python" not in installed.parents  # not the sources
    package = installed.parent
    assert (package / "py.typed").is_file()
    assert (package / "__init__.pyi").is_file()


def test_the_readme_one_liner_works():
    code = (
        "import consor; print(consor.arrange(open('examples/free-text-kitchen.json')"
        ".read())['placements'][0])"
    )
    run = subprocess.run(
        [sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=300
    )
    assert run.returncode == 0, run.stderr
    assert run.stdout.startswith("{'object': 'oat milk', 'container': 'fridge shelf'")


def stub_tree():
    stub = pathlib.Path(consor.__file__).with_name("__init__.pyi")
    return ast.parse(stub.read_text(encoding="utf-8"))


def is_typed_dict(node):
    """A TypedDict of the stub: a type of the returned JSON, not a runtime object."""
    if isinstance(node, ast.ClassDef):
        return any(isinstance(b, ast.Name) and b.id == "TypedDict" for b in node.bases)
    return (
        isinstance(node, ast.Assign)
        and isinstance(node.value, ast.Call)
        and getattr(node.value.func, "id", None) == "TypedDict"
    )


def not_required(annotation):
    """`NotRequired[...]`: a key a total TypedDict may lack."""
    return (
        isinstance(annotation, ast.Subscript)
        and getattr(annotation.value, "id", None) == "NotRequired"
    )


def stub_typed_dicts():
    """Each TypedDict of the stub: its keys and those always there (none when it is
    total=False; all but the NotRequired ones otherwise)."""
    out = {}
    for node in stub_tree().body:
        if isinstance(node, ast.ClassDef) and is_typed_dict(node):
            fields = [n for n in node.body if isinstance(n, ast.AnnAssign)]
            keys = {n.target.id for n in fields}
            total = not any(
                k.arg == "total" and getattr(k.value, "value", True) is False
                for k in node.keywords
            )
            required = {
                n.target.id for n in fields if total and not not_required(n.annotation)
            }
            out[node.name] = (keys, required)
        elif is_typed_dict(node):
            fields = node.value.args[1]
            keys = {k.value for k in fields.keys}
            out[node.targets[0].id] = (keys, keys)
    return out


def stub_docstrings():
    docs = {}
    for node in stub_tree().body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)) and not is_typed_dict(node):
            docs[node.name] = ast.get_docstring(node)
            for sub in getattr(node, "body", []) if isinstance(node, ast.ClassDef) else []:
                if isinstance(sub, ast.FunctionDef) and ast.get_docstring(sub):
                    docs[f"{node.name}.{sub.name}"] = ast.get_docstring(sub)
    return docs


def test_docstrings_match_the_stubs():
    docs = stub_docstrings()
    expected = {
        "ConsorError", "SceneError", "LimitError", "HomeNotFoundError", "Placer",
        "Placer.method", "Placer.arrange", "Placer.knowledge", "Placer.home",
        "Placer.correct", "Placer.forget", "arrange", "knowledge", "schemas",
        "scene_edit_distance",
    }
    assert set(docs) == expected
    for name, doc in docs.items():
        obj = consor
        for part in name.split("."):
            obj = getattr(obj, part)
        runtime = inspect.getdoc(obj)
        assert runtime is not None, name
        # Exceptions' docs are one line in Rust: compare their words.
        assert " ".join(runtime.split()) == " ".join(doc.split()), name
        if not isinstance(obj, type) or not issubclass(obj, Exception):
            assert runtime == doc, name


def test_everything_the_stub_declares_is_exported():
    assert set(consor.__all__) == set(stub_docstrings()) - {
        "Placer.method", "Placer.arrange", "Placer.knowledge", "Placer.home",
        "Placer.correct", "Placer.forget",
    } | {"__version__"}


def check_shape(value, name, typed):
    """`value` has the keys of TypedDict `name`: every required one, none other."""
    keys, required = typed[name]
    assert set(value) <= keys, (name, set(value) - keys)
    assert required <= set(value), (name, required - set(value))


def test_the_stub_types_name_the_returned_keys(placer, tmp_path):
    typed = stub_typed_dicts()
    arranged = placer.arrange(OFFICE.read_text(encoding="utf-8"), ask_below=0.9)
    check_shape(arranged, "Arrangement", typed)
    assert arranged["placements"] and arranged["ask"]
    for p in arranged["placements"]:
        check_shape(p, "Placement", typed)
        if p.get("runner_up") is not None:
            check_shape(p["runner_up"], "RunnerUp", typed)
    for q in arranged["ask"]:
        check_shape(q, "Question", typed)
    entries = placer.knowledge(["decaf coffee", "Apple"])
    for entry in entries:
        check_shape(entry, "KnowledgeEntry", typed)
        check_shape(entry["retail"], "Retail", typed)
        if entry["synset"] is not None:
            check_shape(entry["synset"], "Synset", typed)
    for name, key in [("NearestKnown", "nearest_known"), ("Affordance", "affordances"),
                      ("PropertyValue", "properties")]:
        items = [item for entry in entries for item in entry[key]]
        assert items, key
        for item in items:
            check_shape(item, name, typed)
    check_shape(consor.schemas(["Apple", "Book"]), "SchemaGoals", typed)
    # homes: an arrangement with its note and a remembered placement, the view, an
    # update and what was forgotten
    store = tmp_path / "homes.sqlite"
    scene = json.loads(KITCHEN.read_text(encoding="utf-8"))
    placer.arrange(scene, home="kitchen", store=store)
    scene["scene"]["fridge shelf"] = []
    remembering = placer.arrange(scene, home="kitchen", store=store)
    check_shape(remembering, "Arrangement", typed)
    check_shape(remembering["home"], "HomeNote", typed)
    assert any("remembered" in p for p in remembering["placements"])
    for p in remembering["placements"]:
        check_shape(p, "Placement", typed)
    updated = placer.correct("kitchen", {"oat milk": "door shelf"}, store=store)
    check_shape(updated, "Updated", typed)
    view = placer.home("kitchen", store=store)
    check_shape(view, "HomeView", typed)
    check_shape(view["limits"], "HomeLimits", typed)
    for r in view["receptacles"]:
        check_shape(r, "ReceptacleView", typed)
        for o in r["objects"]:
            check_shape(o, "RememberedObject", typed)
    sources = {o["source"] for r in view["receptacles"] for o in r["objects"]}
    assert sources == {"seen", "placed", "corrected"}
    assert any(r["rule"] is not None for r in view["receptacles"])
    assert any(o["probability"] is not None for r in view["receptacles"] for o in r["objects"])
    for forgotten in (
        placer.forget("kitchen", object="rice", store=store),
        placer.forget("kitchen", store=store),
    ):
        check_shape(forgotten, "Forgotten", typed)


# --- arrange: the CLI's JSON, either key style ------------------------------------


def test_arrange_equals_the_cli_json_for_text_and_dict(placer):
    text = KITCHEN.read_text(encoding="utf-8")
    expected = json.loads(cli("arrange", "--json", KITCHEN))
    assert placer.arrange(text) == expected
    assert placer.arrange(json.loads(text)) == expected
    assert consor.arrange(text) == expected
    first = expected["placements"][0]
    assert set(first) == {
        "object", "container", "probability", "runner_up", "because", "principle",
    }
    assert list(expected) == ["objects", "scene", "placements", "ask", "rules", "method"]


def test_ask_below_equals_the_cli(placer):
    expected = json.loads(cli("arrange", "--json", "--ask-below", "0.9", OFFICE))
    got = placer.arrange(OFFICE.read_text(encoding="utf-8"), ask_below=0.9)
    assert got == expected
    assert got["ask"], "some office placement is under 0.9"
    assert all(q["probability"] < 0.9 for q in got["ask"])


def test_published_key_style_with_each_model():
    text = PUBLISHED.read_text(encoding="utf-8")
    models = ("consor-evidence", "consor-open", "consor-benchmark", "nearest", "context", "affinity")
    for model in models:
        expected = json.loads(cli("arrange", "--json", "--model", model, PUBLISHED))
        got = consor.Placer(model).arrange(text)
        assert got == expected, model
        assert all(isinstance(p["container"], int) for p in got["placements"]), model
    benchmark = consor.Placer("consor-benchmark").arrange(json.loads(text))
    assert benchmark["placements"][0]["probability"] is None
    assert isinstance(benchmark["placements"][0]["similarity"], float)


def test_a_checkpoint_path_is_a_model():
    placer = consor.Placer(str(REPO / "models" / "consor.ckpt"))
    assert "consor.ckpt" in placer.method
    assert placer.arrange(PUBLISHED.read_text(encoding="utf-8"))["placements"]


def test_threads_placing_at_once_equal_serial(placer):
    scenes = [KITCHEN.read_text(encoding="utf-8"), OFFICE.read_text(encoding="utf-8")]
    serial = [placer.arrange(s) for s in scenes]
    results = {}
    errors = []

    def work(i):
        try:
            results[i] = [placer.arrange(scenes[(i + j) % 2]) for j in range(6)]
        except Exception as e:  # reported below, with the thread
            errors.append((i, e))

    threads = [threading.Thread(target=work, args=(i,)) for i in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors
    for i, got in results.items():
        for j, arranged in enumerate(got):
            assert arranged == serial[(i + j) % 2]
    assert len(results) == 8


def test_the_input_dict_is_not_changed(placer):
    scene = json.loads(KITCHEN.read_text(encoding="utf-8"))
    before = copy.deepcopy(scene)
    placer.arrange(scene)
    assert scene == before


# --- errors: one family, the CLI's messages, positions ----------------------------


def test_error_classes_are_one_family():
    assert issubclass(consor.ConsorError, ValueError)
    assert issubclass(consor.SceneError, consor.ConsorError)
    assert issubclass(consor.LimitError, consor.ConsorError)
    assert not issubclass(consor.LimitError, consor.SceneError)
    assert issubclass(consor.HomeNotFoundError, consor.ConsorError)
    assert not issubclass(consor.HomeNotFoundError, consor.SceneError)


def test_malformed_text_gives_the_position_and_the_cli_message(placer):
    text = '{"scene": {"shelf": ["cup"],\n "table": [42]}}'
    with pytest.raises(consor.SceneError) as caught:
        placer.arrange(text)
    assert (caught.value.line, caught.value.column) == (2, 13)
    code, stderr = cli("arrange", "-", stdin=text, ok=False)
    assert code == 2
    assert stderr.startswith("error: <stdin>:2:13: ")
    assert str(caught.value) == "<string>" + stderr[len("error: <stdin>") :]


def test_truncated_text_gives_the_position(placer):
    text = '{"scene": {"shelf": ["cup"]'
    with pytest.raises(consor.SceneError) as caught:
        placer.arrange(text)
    # serde_json puts an early end at the last character read
    assert (caught.value.line, caught.value.column) == (1, len(text))
    assert "EOF" in str(caught.value)
    code, stderr = cli("arrange", "-", stdin=text, ok=False)
    assert str(caught.value) == "<string>" + stderr[len("error: <stdin>") :]


def test_a_bad_dict_is_a_scene_error_without_position(placer):
    with pytest.raises(consor.SceneError) as caught:
        placer.arrange({"scene": {"shelf": ["cup"], "table": [42]}})
    assert caught.value.line is None and caught.value.column is None
    code, stderr = cli(
        "arrange", "-", stdin='{"scene": {"shelf": ["cup"], "table": [42]}}', ok=False
    )
    # the CLI's message, less its position
    assert stderr == "error: <stdin>:1:41: " + str(caught.value)
    assert str(caught.value).startswith("invalid type: integer `42`, expected an object name")
    for not_a_scene in ([1, 2], 7, None, b"{}"):
        with pytest.raises(consor.SceneError):
            placer.arrange(not_a_scene)


def test_unknown_key_and_null_name_the_problem(placer):
    with pytest.raises(consor.SceneError) as caught:
        placer.arrange('{"scene": {"shelf": ["cup"], "table": ["mug"]}, "goal": 1}')
    assert "goal" in str(caught.value) and caught.value.line == 1
    with pytest.raises(consor.SceneError) as caught:
        placer.arrange('{"scene": {"shelf": ["cup"], "table": null}}')
    assert "null is not a value here" in str(caught.value)


def test_nothing_on_the_table_is_a_scene_error(placer):
    with pytest.raises(consor.SceneError) as caught:
        placer.arrange({"scene": {"shelf": ["cup"], "table": []}})
    assert str(caught.value) == "nothing is on the table, so there is nothing to put away"
    assert caught.value.line is None


def test_benchmark_model_refuses_named_scenes_as_a_scene_error():
    with pytest.raises(consor.SceneError) as caught:
        consor.Placer("consor-benchmark").arrange(KITCHEN.read_text(encoding="utf-8"))
    assert "67 ConSOR objects" in str(caught.value)


def test_too_many_receptacles_is_a_limit_error(placer):
    scene = {"scene": {f"shelf {i}": [] for i in range(129)}}
    scene["scene"]["table"] = ["cup"]
    with pytest.raises(consor.LimitError) as caught:
        placer.arrange(scene)
    # refused where the 129th receptacle is read, not after reading them all
    assert str(caught.value) == "the scene has more than 128 receptacles; at most 128 are taken"
    code, stderr = cli("arrange", "-", stdin=json.dumps(scene), ok=False)
    assert code == 2 and stderr.endswith(str(caught.value))


def test_too_many_objects_is_a_limit_error(placer):
    scene = {"scene": {"shelf": ["cup"] * 300, "table": ["mug"] * 201}}
    with pytest.raises(consor.LimitError, match="more than 500 objects; at most 500"):
        placer.arrange(scene)
    with pytest.raises(consor.LimitError) as caught:
        placer.arrange(json.dumps(scene))
    assert caught.value.args[0].startswith("<string>:1:")


def test_bad_ask_below_and_bad_model_are_consor_errors(placer):
    with pytest.raises(consor.ConsorError) as caught:
        placer.arrange(KITCHEN.read_text(encoding="utf-8"), ask_below=2.0)
    assert type(caught.value) is consor.ConsorError
    assert str(caught.value) == "ask_below must be a probability from 0 to 1, not 2"
    with pytest.raises(consor.ConsorError, match="no-such-model.ckpt"):
        consor.Placer("no-such-model.ckpt")
    with pytest.raises(ValueError):
        consor.Placer("no-such-model.ckpt")


# --- knowledge, schemas, scene edit distance ---------------------------------------


def test_knowledge_equals_the_cli(placer):
    names = ["Folgers instant coffee", "dark purple socks", "Apple"]
    expected = json.loads(cli("knowledge", "--json", *names))
    assert placer.knowledge(names) == expected
    assert consor.knowledge(names) == expected
    assert [e["name"] for e in expected] == names


def test_knowledge_takes_any_number_of_names(placer):
    names = [f"box {i}" for i in range(205)]
    entries = placer.knowledge(names)
    assert [e["name"] for e in entries] == names


def test_knowledge_refuses_an_empty_name(placer):
    with pytest.raises(consor.ConsorError, match="empty"):
        placer.knowledge(["cup", "  "])


def test_schemas_equal_the_cli():
    objects = ["Apple", "Potato", "Cup", "Bowl", "Book", "Pen"]
    expected = json.loads(cli("schemas", "--json", *objects))
    got = consor.schemas(objects)
    assert got == expected
    assert set(got) == {"class", "utility", "affordance", "ooe", "aliased"}


def test_schemas_errors():
    with pytest.raises(consor.ConsorError, match="Teapot"):
        consor.schemas(["Apple", "Teapot"])
    with pytest.raises(consor.LimitError, match="201 objects given; at most 200"):
        consor.schemas(["Apple"] * 201)


def test_scene_edit_distance_equals_the_cli(tmp_path):
    a = {"scene": {"1": ["Apple", "Potato"], "2": ["Cup"], "table": []}}
    b = {"scene": {"1": ["Apple"], "2": ["Cup", "Potato"], "table": []}}
    c = {"scene": {"1": ["Apple"], "2": ["Cup"], "table": []}}
    paths = []
    for name, scene in (("a", a), ("b", b), ("c", c)):
        path = tmp_path / f"{name}.json"
        path.write_text(json.dumps(scene), encoding="utf-8")
        paths.append(path)
    assert cli("sed", paths[0], paths[1]).strip() == "1"
    assert consor.scene_edit_distance(a, b) == 1
    assert consor.scene_edit_distance(json.dumps(a), b) == 1
    assert consor.scene_edit_distance(a, a) == 0
    assert cli("sed", paths[0], paths[2]).strip() == "inf"
    assert consor.scene_edit_distance(a, c) is None


def test_scene_edit_distance_bad_scene_has_its_position():
    with pytest.raises(consor.SceneError) as caught:
        consor.scene_edit_distance('{"scene": {"1": ["Teapot"], "table": []}}', "{}")
    assert caught.value.line == 1 and "Teapot" in str(caught.value)
