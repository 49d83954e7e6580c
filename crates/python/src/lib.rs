//! `consor._native`, the compiled half of the `consor` Python package: thin over
//! `consor-service`, as the CLI and the server are. It converts Python values to the
//! service's types and back (through serde: pythonize), releases the GIL while
//! placing, and raises the service's errors as `consor.ConsorError` and its
//! subclasses with the CLI's messages. `python/consor/__init__.pyi` documents the
//! Python API; `tests/test_consor.py` and `tests/test_homes.py` test the built wheel.

use consor_home::{HomeError, HomeName, HomeStore, StoreLocation};
use consor_knowledge::Knowledge;
use consor_scene::named::limit_or_json;
use consor_scene::{within_limits, NamedScene, Scene, SceneError as SceneFault};
use consor_service::homes::{self, Corrections, Forget};
use consor_service::{answers, Limits, ModelChoice, Placer, ServiceError};
use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use serde::de::DeserializeOwned;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, OnceLock};

create_exception!(
    consor,
    ConsorError,
    PyValueError,
    "Every error consor raises: a ValueError whose message is the CLI's."
);
create_exception!(
    consor,
    SceneError,
    ConsorError,
    "A scene that cannot be read or placed. ``line`` and ``column`` (1-based) locate the \
     fault when the scene was JSON text; they are None for a dict or a fault of the \
     whole scene."
);
create_exception!(
    consor,
    LimitError,
    ConsorError,
    "An input past one of consor's limits (objects or receptacles of a scene, names \
     asked about at once)."
);
create_exception!(
    consor,
    HomeNotFoundError,
    ConsorError,
    "A home its store has never written (or has forgotten): raised by ``Placer.home`` \
     and ``Placer.forget`` for an unknown name."
);

/// What text scenes are called in messages, as the CLI names a file ("<string>:1:5: …").
const SOURCE: &str = "<string>";

/// The service's error as the Python exception of its kind.
fn service_error(e: ServiceError) -> PyErr {
    match e {
        ServiceError::Limit(message) => LimitError::new_err(message),
        ServiceError::Scene(message) => SceneError::new_err(message),
        e => ConsorError::new_err(e.to_string()),
    }
}

/// A home name as given, refused (a ConsorError) with the reason.
fn home_name(name: &str) -> PyResult<HomeName> {
    HomeName::new(name).map_err(|e| service_error(e.into()))
}

/// The error for a home its store does not hold, with the CLI's message.
fn not_found(home: &HomeName) -> PyErr {
    HomeNotFoundError::new_err(format!("no home is called {home}"))
}

/// How many home stores one Placer (or the module functions) keeps open.
const OPEN_STORES: usize = 8;

/// The home stores opened so far, by absolute path: each opened once (one SQLite
/// connection, shared by the threads) and kept, the least recently used closed past
/// [`OPEN_STORES`] (once no call still uses it).
struct Stores(Mutex<Vec<(PathBuf, Arc<HomeStore>)>>);

impl Stores {
    const fn new() -> Stores {
        Stores(Mutex::new(Vec::new()))
    }

    /// The store at `path` (default: [`HomeStore::default_path`], read now), opened on
    /// first use. Call it with the GIL released: opening may create and migrate a file.
    fn get(&self, path: Option<&Path>) -> Result<Arc<HomeStore>, ServiceError> {
        let path = match path {
            Some(p) => p.to_path_buf(),
            None => HomeStore::default_path().ok_or(HomeError::NoDataFolder)?,
        };
        if path.as_os_str().is_empty() {
            return Err(ServiceError::Unprocessable(
                "the home store's path is empty".into(),
            ));
        }
        // A PostgreSQL URL (`postgres://…`) is kept by its text; another scheme is
        // refused (ValueError), never made a file of.
        let location = match path.to_str() {
            Some(text) => StoreLocation::parse(text)
                .map_err(|e| ServiceError::Unprocessable(e.to_string()))?,
            None => StoreLocation::Path(path.clone()),
        };
        let path = match &location {
            StoreLocation::Postgres(url) => PathBuf::from(url.secret()),
            // Keyed by the absolute path, so that a relative one still names the same
            // file after the working folder changes.
            StoreLocation::Path(_) => std::path::absolute(&path)
                .map_err(|e| ServiceError::Unprocessable(format!("{}: {e}", path.display())))?,
        };
        let mut open = self.0.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(i) = open.iter().position(|(p, _)| *p == path) {
            let entry = open.remove(i);
            let store = entry.1.clone();
            open.push(entry);
            return Ok(store);
        }
        // Opened under the lock: two threads asking for a new path open it once.
        let store = Arc::new(match location {
            StoreLocation::Postgres(_) => HomeStore::open_location(&location)?,
            StoreLocation::Path(_) => HomeStore::open(&path)?,
        });
        if open.len() >= OPEN_STORES {
            open.remove(0);
        }
        open.push((path, store.clone()));
        Ok(store)
    }
}

/// A `SceneError` with the position of the fault in the text, if any.
fn scene_error(py: Python<'_>, message: String, at: Option<(usize, usize)>) -> PyErr {
    let err = SceneError::new_err(message);
    if let Some((line, column)) = at {
        let value = err.value(py);
        if let Err(e) = value
            .setattr("line", line)
            .and_then(|()| value.setattr("column", column))
        {
            return e;
        }
    }
    err
}

/// A scene read from JSON text or from Python values (a dict) by the same serde code,
/// so that both give the CLI's messages (a dict's without a position); a named scene
/// stops being read where it passes one of `limits` (a `LimitError`).
fn read<T: DeserializeOwned>(scene: &Bound<'_, PyAny>, limits: Limits) -> PyResult<T> {
    let py = scene.py();
    let fault = |e: SceneFault| match e {
        e @ SceneFault::Limit { .. } => LimitError::new_err(e.to_string()),
        e => scene_error(py, e.to_string(), e.position()),
    };
    if let Ok(text) = scene.cast::<PyString>() {
        let text: String = text.extract()?;
        let (read, passed) = within_limits(limits.reading(), || serde_json::from_str(&text));
        return read.map_err(|e| fault(limit_or_json(SceneFault::from_json(SOURCE, &e), passed)));
    }
    // Through a JSON value, so that a bad value gets the message the CLI gives it
    // (json.dumps and serde_json on its text measured no faster: scripts/bench-python).
    let value: serde_json::Value =
        pythonize::depythonize(scene).map_err(|e| scene_error(py, e.to_string(), None))?;
    let (read, passed) = within_limits(limits.reading(), || serde_json::from_value(value));
    read.map_err(|e| match passed {
        true => LimitError::new_err(consor_scene::json_message(&e)),
        false => scene_error(py, consor_scene::json_message(&e), None),
    })
}

/// A serde value as Python values (dicts, lists, str, int, float, None), built value
/// by value (pythonize): measured faster than JSON text and `json.loads`
/// (scripts/bench-python).
fn to_python<'py>(py: Python<'py>, value: &impl serde::Serialize) -> PyResult<Bound<'py, PyAny>> {
    pythonize::pythonize(py, value).map_err(|e| ConsorError::new_err(e.to_string()))
}

/// A model loaded once, shared by every thread that places with it.
///
/// ``model`` is ``"consor-evidence"`` (the default: any names, the placed objects'
/// evidence first), ``"consor-open"`` (the open-vocabulary network),
/// ``"consor-benchmark"`` (the 67 ConSOR objects, similarities), the no-learning
/// ``"nearest"``, ``"context"`` or ``"affinity"`` (similarities), or the path of a
/// checkpoint file of either network. ``sequential`` applies to consor-benchmark:
/// place one object at a time, most confident first (True) or all at once as the
/// paper does (False). The GIL is released while loading and placing.
///
/// Raises ConsorError when the model cannot be loaded.
#[pyclass(frozen, name = "Placer", module = "consor")]
struct PyPlacer {
    placer: Arc<Placer>,
    stores: Stores,
}

#[pymethods]
impl PyPlacer {
    #[new]
    #[pyo3(signature = (model = "consor-evidence", *, sequential = true))]
    fn new(py: Python<'_>, model: &str, sequential: bool) -> PyResult<Self> {
        let choice = ModelChoice::parse(model).map_err(service_error)?;
        let placer = py
            .detach(|| Placer::load(&choice, sequential, Limits::default()))
            .map_err(service_error)?;
        Ok(PyPlacer {
            placer: Arc::new(placer),
            stores: Stores::new(),
        })
    }

    /// Puts every table object of ``scene`` away.
    ///
    /// Returns the ``consor arrange --json`` object: the arranged scene (``objects``,
    /// ``scene``), ``placements`` (``object``, ``container``, ``probability``,
    /// ``runner_up``, ``because``, ``principle``), ``ask``, ``rules`` and ``method``.
    /// With ``ask_below``, objects whose probability is under it stay on the table and
    /// are asked about in ``ask`` instead.
    ///
    /// With ``home`` (its name: ASCII letters, digits, ``-``, ``_`` and ``.``, at most
    /// 64), the scene is placed with what that home remembers (consor-evidence only),
    /// then today's view and the placements are remembered, as ``consor arrange --home``
    /// does: the answer gains ``home`` (``name``, ``recalled``, ``overridden``,
    /// ``evicted``) and each placement that rests on a memory its ``remembered``.
    /// ``store`` is the path of the home store (SQLite), or a PostgreSQL URL
    /// (``postgres://…``, shared by several servers; default
    /// ``$CONSOR_DATA/homes.sqlite``, else ``consor/homes.sqlite`` in the XDG data
    /// folder), opened once by this Placer and kept.
    ///
    /// Raises SceneError for a scene that cannot be read or placed, LimitError past
    /// 500 objects or 128 receptacles, ConsorError for a bad ``ask_below``, a bad home
    /// name, a ``store`` without a ``home``, a store that cannot be opened.
    #[pyo3(signature = (scene, *, ask_below = None, home = None, store = None))]
    fn arrange<'py>(
        &self,
        scene: &Bound<'py, PyAny>,
        ask_below: Option<f64>,
        home: Option<&str>,
        store: Option<PathBuf>,
    ) -> PyResult<Bound<'py, PyAny>> {
        arrange_with(&self.placer, &self.stores, scene, ask_below, home, store)
    }

    /// What the home ``name`` remembers: the ``consor home show --json`` object
    /// (``name``, ``created``, ``updated``, ``receptacles``, each with its ``name``,
    /// ``last_seen``, ``objects`` (``object``, ``source``, ``probability``, ``at``) and
    /// ``rule``; ``evicted``, ``limits``, ``bytes``). Times are Unix seconds; a
    /// ``source`` is ``"seen"``, ``"placed"`` (by consor) or ``"corrected"`` (by a
    /// person). ``store`` is as for ``arrange``.
    ///
    /// Raises HomeNotFoundError for a home never written, ConsorError for a bad home
    /// name or a store that cannot be opened.
    #[pyo3(signature = (name, *, store = None))]
    fn home<'py>(
        &self,
        py: Python<'py>,
        name: &str,
        store: Option<PathBuf>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let home = home_name(name)?;
        let view = py
            .detach(|| {
                let store = self.stores.get(store.as_deref())?;
                self.placer.home_view(&store, &home)
            })
            .map_err(service_error)?
            .ok_or_else(|| not_found(&home))?;
        to_python(py, &view)
    }

    /// A person's corrections of the home ``name``, as by ``consor home correct``: each
    /// object of ``corrections`` (object name → receptacle name) is remembered in that
    /// receptacle and nowhere else; corrections weigh most in the home's next
    /// arrangements. A home never written is made. Returns ``home``, ``changed``
    /// (memories written or removed) and ``evicted`` (memories dropped by the home's
    /// limits). ``store`` is as for ``arrange``.
    ///
    /// Raises ConsorError for a bad home name, no corrections, a name that is not a
    /// string, an empty or over-long object or receptacle name, a store that cannot be
    /// opened.
    #[pyo3(signature = (name, corrections, *, store = None))]
    fn correct<'py>(
        &self,
        py: Python<'py>,
        name: &str,
        corrections: &Bound<'py, PyAny>,
        store: Option<PathBuf>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let home = home_name(name)?;
        // Read by the service's own serde type, in the dict's order.
        let wrapped = PyDict::new(py);
        wrapped.set_item("corrections", corrections)?;
        let corrections: Corrections = pythonize::depythonize(wrapped.as_any())
            .map_err(|e| ConsorError::new_err(format!("corrections: {e}")))?;
        if corrections.corrections.is_empty() {
            return Err(ConsorError::new_err(
                "no corrections given: pass {object: receptacle}",
            ));
        }
        let updated = py
            .detach(|| {
                let store = self.stores.get(store.as_deref())?;
                homes::correct(&store, &home, &corrections, homes::now())
            })
            .map_err(service_error)?;
        to_python(py, &updated)
    }

    /// Forgets what the home ``name`` remembers, as by ``consor home forget``: all of
    /// it, or only the ``receptacle`` and what it is remembered to hold, or only the
    /// ``object``, wherever it is remembered. Returns ``home``, ``forgot`` (``"home"``,
    /// ``"receptacle"`` or ``"object"``), ``name`` (the receptacle or object; None for
    /// the home) and ``removed`` (memories removed). ``store`` is as for ``arrange``.
    ///
    /// Raises HomeNotFoundError for a home never written, ConsorError for a bad home
    /// name, both ``receptacle`` and ``object``, a store that cannot be opened.
    #[pyo3(signature = (name, *, receptacle = None, object = None, store = None))]
    fn forget<'py>(
        &self,
        py: Python<'py>,
        name: &str,
        receptacle: Option<String>,
        object: Option<String>,
        store: Option<PathBuf>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let home = home_name(name)?;
        let what = match (receptacle, object) {
            (Some(_), Some(_)) => {
                return Err(ConsorError::new_err(
                    "forget one receptacle or one object at a time, not both",
                ))
            }
            (Some(r), None) => Forget::receptacle(&r).map_err(service_error)?,
            (None, Some(o)) => Forget::object(&o).map_err(service_error)?,
            (None, None) => Forget::Home,
        };
        let forgotten = py
            .detach(|| {
                let store = self.stores.get(store.as_deref())?;
                homes::forget(&store, &home, &what)
            })
            .map_err(service_error)?
            .ok_or_else(|| not_found(&home))?;
        to_python(py, &forgotten)
    }

    /// What consor knows or infers about each name: the ``consor knowledge --json``
    /// entries, in order (any number of names), each with its ``properties`` (property,
    /// value, confidence, source, cue) and ``labels`` ("size 2T").
    ///
    /// Raises ConsorError for an empty or over-long name.
    fn knowledge<'py>(&self, py: Python<'py>, names: Vec<String>) -> PyResult<Bound<'py, PyAny>> {
        knowledge_with(py, &self.placer, names)
    }

    /// Which model places scenes, in words (the ``method`` of every arrangement).
    #[getter]
    fn method(&self) -> &str {
        self.placer.method()
    }

    fn __repr__(&self) -> String {
        format!("consor.Placer({:?})", self.placer.method())
    }

    /// Seconds of each of `repeats` calls of the Rust `Placer::arrange` on `scene`
    /// (read once), GIL released: the baseline of `scripts/bench-python`.
    fn _rust_arrange_seconds(
        &self,
        py: Python<'_>,
        scene: &Bound<'_, PyAny>,
        repeats: usize,
    ) -> PyResult<Vec<f64>> {
        let scene: NamedScene = read(scene, self.placer.limits())?;
        py.detach(|| {
            (0..repeats)
                .map(|_| {
                    let start = std::time::Instant::now();
                    std::hint::black_box(self.placer.arrange(&scene, None)?);
                    Ok(start.elapsed().as_secs_f64())
                })
                .collect::<Result<Vec<f64>, ServiceError>>()
        })
        .map_err(service_error)
    }
}

fn arrange_with<'py>(
    placer: &Placer,
    stores: &Stores,
    scene: &Bound<'py, PyAny>,
    ask_below: Option<f64>,
    home: Option<&str>,
    store: Option<PathBuf>,
) -> PyResult<Bound<'py, PyAny>> {
    let py = scene.py();
    let home = home.map(home_name).transpose()?;
    if home.is_none() && store.is_some() {
        return Err(ConsorError::new_err(
            "a home store is read only for a home: give home= with store=",
        ));
    }
    let scene: NamedScene = read(scene, placer.limits())?;
    let arranged = py
        .detach(|| match &home {
            None => placer.arrange(&scene, ask_below),
            Some(home) => {
                let store = stores.get(store.as_deref())?;
                placer.arrange_for_home(&scene, ask_below, &store, home, homes::now())
            }
        })
        .map_err(service_error)?;
    to_python(py, &arranged)
}

fn knowledge_with<'py>(
    py: Python<'py>,
    placer: &Placer,
    names: Vec<String>,
) -> PyResult<Bound<'py, PyAny>> {
    let entries = py
        .detach(|| {
            let vocabulary = placer.vocabulary();
            answers::describe_all(vocabulary, &names).map(|described| {
                described
                    .iter()
                    .map(|d| answers::description_json(vocabulary, d))
                    .collect::<Vec<_>>()
            })
        })
        .map_err(service_error)?;
    to_python(py, &entries)
}

/// The placer of the module functions: the default method, loaded on first use.
fn default_placer(py: Python<'_>) -> PyResult<Arc<Placer>> {
    static LOADED: OnceLock<Arc<Placer>> = OnceLock::new();
    static LOADING: Mutex<()> = Mutex::new(());
    if let Some(placer) = LOADED.get() {
        return Ok(placer.clone());
    }
    py.detach(|| {
        // One thread loads; the others wait for it rather than load again.
        let _loading = LOADING
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        if let Some(placer) = LOADED.get() {
            return Ok(placer.clone());
        }
        let placer = Arc::new(Placer::load(
            &ModelChoice::evidence(),
            true,
            Limits::default(),
        )?);
        Ok(LOADED.get_or_init(|| placer).clone())
    })
    .map_err(service_error)
}

/// The home stores of the module functions (the default Placer's).
static DEFAULT_STORES: Stores = Stores::new();

/// ``Placer().arrange(scene, ask_below=..., home=..., store=...)`` with a default
/// Placer (consor-evidence) made on first use and shared by every later call, as are
/// the home stores it opens.
#[pyfunction]
#[pyo3(signature = (scene, *, ask_below = None, home = None, store = None))]
fn arrange<'py>(
    scene: &Bound<'py, PyAny>,
    ask_below: Option<f64>,
    home: Option<&str>,
    store: Option<PathBuf>,
) -> PyResult<Bound<'py, PyAny>> {
    let placer = default_placer(scene.py())?;
    arrange_with(&placer, &DEFAULT_STORES, scene, ask_below, home, store)
}

/// ``Placer().knowledge(names)`` with the default Placer.
#[pyfunction]
fn knowledge(py: Python<'_>, names: Vec<String>) -> PyResult<Bound<'_, PyAny>> {
    let placer = default_placer(py)?;
    knowledge_with(py, &placer, names)
}

/// The goal of a multiset of ConSOR objects under each schema: the ``consor schemas
/// --json`` object (``class``, ``utility``, ``affordance``, ``ooe``: lists of
/// containers' object names, or None where the schema rejects the multiset;
/// ``aliased``).
///
/// Raises ConsorError for a name that is not one of the 67 ConSOR objects, LimitError
/// past 200 objects.
#[pyfunction]
fn schemas(py: Python<'_>, objects: Vec<String>) -> PyResult<Bound<'_, PyAny>> {
    let knowledge = Knowledge::builtin();
    let goals = py
        .detach(|| {
            let objects = answers::resolve(knowledge, &objects)?;
            answers::schema_goals(knowledge, &objects)
        })
        .map_err(service_error)?;
    to_python(py, &answers::schema_goals_json(knowledge, &goals))
}

/// The scene edit distance between two published-style scenes (``consor sed``):
/// the fewest object moves that turn ``a`` into ``b``, the containers matched in the
/// best order; None (infinite) when the scenes have different numbers of containers or
/// different object multisets.
///
/// Raises SceneError for a scene that cannot be read.
#[pyfunction]
fn scene_edit_distance(a: &Bound<'_, PyAny>, b: &Bound<'_, PyAny>) -> PyResult<Option<usize>> {
    let py = a.py();
    let a: Scene = read(a, Limits::default())?;
    let b: Scene = read(b, Limits::default())?;
    Ok(py.detach(|| consor_scene::scene_edit_distance(&a, &b)))
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    let scene_error = py.get_type::<SceneError>();
    // No position unless an instance has one.
    scene_error.setattr("line", py.None())?;
    scene_error.setattr("column", py.None())?;
    m.add("ConsorError", py.get_type::<ConsorError>())?;
    m.add("SceneError", scene_error)?;
    m.add("LimitError", py.get_type::<LimitError>())?;
    m.add("HomeNotFoundError", py.get_type::<HomeNotFoundError>())?;
    m.add_class::<PyPlacer>()?;
    m.add_function(wrap_pyfunction!(arrange, m)?)?;
    m.add_function(wrap_pyfunction!(knowledge, m)?)?;
    m.add_function(wrap_pyfunction!(schemas, m)?)?;
    m.add_function(wrap_pyfunction!(scene_edit_distance, m)?)?;
    Ok(())
}
