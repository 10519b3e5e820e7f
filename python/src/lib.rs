//! The Python package `bfp_force`: the library's scenes, tiers, recordings
//! and kinetics behind a thin PyO3 layer. Every answer comes from the code
//! the `bfp` CLI runs (src/cli/*'s computing functions, the tiers'
//! [`Estimator`], the offline re-analysis of src/tools), and every dict is
//! the CLI's `--json` parsed; this file only translates between Python
//! objects and those calls, and releases the GIL while they run.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use anyhow::{anyhow, bail, Context};
use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString};
use serde_json::Value;

use bfp_force::cli;
use bfp_force::model::SolveOptions;
use bfp_force::scene::{ParamError, ParamValue, Params, Reader, Tier, PARAMS};
use bfp_force::tiers::{guard_finite, Estimate, Estimator, Status};

/// The error the CLI would print (its one line, without `bfp: `), as a
/// ValueError.
fn value_error(e: anyhow::Error) -> PyErr {
    PyValueError::new_err(format!("{e:#}"))
}

/// A JSON value of the CLI's as the Python object `json.loads` makes of
/// its text: numbers read back to the bit (Rust writes the shortest
/// round-trip digits, Python reads them correctly rounded), null as None,
/// the CLI's `"inf"` strings as they are.
fn from_json<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(v).map_err(|e| value_error(e.into()))?;
    py.import("json")?.call_method1("loads", (text,))
}

/// A Python value as a ROS parameter value (as a params file's YAML types it).
fn param_value(name: &str, v: &Bound<'_, PyAny>) -> Result<ParamValue, ParamError> {
    if v.is_instance_of::<PyBool>() {
        return Ok(ParamValue::Bool(v.extract().unwrap_or_default()));
    }
    if v.is_instance_of::<PyInt>() {
        if let Ok(i) = v.extract::<i64>() {
            return Ok(ParamValue::Integer(i));
        }
    }
    if v.is_instance_of::<PyString>() {
        return Ok(ParamValue::String(v.extract().unwrap_or_default()));
    }
    // Python floats, numpy scalars and anything else with __float__.
    if let Ok(x) = v.extract::<f64>() {
        return Ok(ParamValue::Double(x));
    }
    Err(ParamError::Invalid {
        name: name.to_string(),
        value: v
            .repr()
            .map(|r| r.to_string())
            .unwrap_or_else(|_| "?".into()),
        reason: "must be a number or a string".into(),
    })
}

/// `params` with the keyword arguments `keys` set, all at once and then
/// validated (as a params file's keys are read).
fn with_keys(mut params: Params, keys: Option<&Bound<'_, PyDict>>) -> PyResult<Params> {
    let Some(keys) = keys else {
        return Ok(params);
    };
    let mut values: Vec<(String, ParamValue)> = Vec::new();
    for (k, v) in keys.iter() {
        let name: String = k.extract()?;
        let value = param_value(&name, &v).map_err(|e| value_error(e.into()))?;
        values.push((name, value));
    }
    params
        .set_many(values.iter().map(|(k, v)| (k.as_str(), v.clone())))
        .map_err(|e| value_error(e.into()))?;
    Ok(params)
}

fn tier_of(tier: &str) -> PyResult<Tier> {
    tier.parse::<Tier>()
        .map_err(|e| value_error(anyhow::Error::from(e).context("tier")))
}

/// The CLI's default integrator tolerance (`--tolerance`).
fn tolerance() -> f64 {
    SolveOptions::default().tolerance
}

/// The tiers by number (an estimate's `tier` column is its index here).
const TIERS: [Tier; 4] = [Tier::Linear, Tier::Table, Tier::Exact, Tier::Auto];

/// Room for `n` values, in memory the kernel may back with huge pages:
/// a column of 10^6 samples is 8 MB, and faulting it in 4 KiB pages (2000
/// faults, each a VM exit on a KVM guest) cost more than the tier's own
/// work, and serialised two threads on the page-fault path.
fn column_vec<T>(n: usize) -> Vec<T> {
    let v: Vec<T> = Vec::with_capacity(n);
    #[cfg(target_os = "linux")]
    {
        const HUGE: usize = 2 << 20;
        let bytes = n * std::mem::size_of::<T>();
        if bytes >= 2 * HUGE {
            let start = (v.as_ptr() as usize).next_multiple_of(HUGE);
            let end = (v.as_ptr() as usize + bytes) & !(HUGE - 1);
            if end > start {
                // SAFETY: the range lies inside the Vec's own allocation;
                // MADV_HUGEPAGE changes how it is backed, never its contents.
                unsafe {
                    libc::madvise(start as *mut libc::c_void, end - start, libc::MADV_HUGEPAGE);
                }
            }
        }
    }
    v
}

/// The columns of `Scene.forces`, one entry per sample, as ForceEstimate
/// carries them on the wire.
#[derive(Default)]
struct Columns {
    force: Vec<f64>,
    deflection: Vec<f64>,
    contact_radius: Vec<f64>,
    stiffness: Vec<f64>,
    tension: Vec<f64>,
    curvature_radius: Vec<f64>,
    projection_length: Vec<f64>,
    error_bound: Vec<f64>,
    force_error: Vec<f64>,
    force_uncertainty: Vec<f64>,
    valid: Vec<bool>,
    /// `Status as u8` (its index in [`Status::ALL`]).
    status: Vec<u8>,
    /// The index in [`TIERS`].
    tier: Vec<u8>,
}

impl Columns {
    fn with_capacity(n: usize) -> Columns {
        Columns {
            force: column_vec(n),
            deflection: column_vec(n),
            contact_radius: column_vec(n),
            stiffness: column_vec(n),
            tension: column_vec(n),
            curvature_radius: column_vec(n),
            projection_length: column_vec(n),
            error_bound: column_vec(n),
            force_error: column_vec(n),
            force_uncertainty: column_vec(n),
            valid: column_vec(n),
            status: column_vec(n),
            tier: column_vec(n),
        }
    }

    /// One estimate, its fields as `estimate_message` (src/ros/pipeline.rs)
    /// puts them into a ForceEstimate: `error_bound` relative,
    /// `force_error` absolute.
    fn push(&mut self, e: &Estimate) {
        self.force.push(e.force);
        self.deflection.push(e.deflection);
        self.contact_radius.push(e.contact_radius);
        self.stiffness.push(e.stiffness);
        self.tension.push(e.tension);
        self.curvature_radius.push(e.curvature_radius);
        self.projection_length.push(e.projection_length);
        self.error_bound.push(e.relative_error_bound());
        self.force_error.push(e.error_bound);
        self.force_uncertainty.push(e.force_uncertainty);
        self.valid.push(e.valid);
        self.status.push(e.status as u8);
        self.tier
            .push(TIERS.iter().position(|t| *t == e.tier).unwrap_or(3) as u8);
    }

    fn into_dict(self, py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
        let d = PyDict::new(py);
        for (key, v) in [
            ("force", self.force),
            ("deflection", self.deflection),
            ("contact_radius", self.contact_radius),
            ("stiffness", self.stiffness),
            ("tension", self.tension),
            ("curvature_radius", self.curvature_radius),
            ("projection_length", self.projection_length),
            ("error_bound", self.error_bound),
            ("force_error", self.force_error),
            ("force_uncertainty", self.force_uncertainty),
        ] {
            d.set_item(key, PyArray1::from_vec(py, v))?;
        }
        d.set_item("valid", PyArray1::from_vec(py, self.valid))?;
        // The names as str objects, by numpy's take on the codes: an
        // object array (8 bytes a sample, every entry one of a few strings).
        let np = py.import("numpy")?;
        let names = |list: Vec<&str>| -> PyResult<Bound<'_, PyAny>> {
            let kwargs = PyDict::new(py);
            kwargs.set_item("dtype", "object")?;
            np.call_method("array", (PyList::new(py, list)?,), Some(&kwargs))
        };
        let status_names = names(Status::ALL.iter().map(|s| s.as_str()).collect())?;
        let tier_names = names(TIERS.iter().map(|t| t.as_str()).collect())?;
        d.set_item(
            "status",
            status_names.call_method1("take", (PyArray1::from_vec(py, self.status),))?,
        )?;
        d.set_item(
            "tier",
            tier_names.call_method1("take", (PyArray1::from_vec(py, self.tier),))?,
        )?;
        Ok(d)
    }
}

/// Estimators kept per (tier, pressure) at most; past it the cache starts
/// afresh.
const CACHED_ESTIMATORS: usize = 16;

/// A scene: the keys of a params file (`bfp --params`), SI units; without
/// keys the paper's example cell (R0 3 um, Rp 1.25 um, Rc 0.75 um, Lp0 4 um,
/// fixed contact, dp 245.16625 Pa).
///
/// `Scene(pipette_radius=1.2e-6, contact="free")` sets keys over the
/// defaults; a bad key or value raises ValueError with the CLI's message
/// naming the key. A scene is immutable and may be shared by threads.
#[pyclass(frozen, module = "bfp_force")]
struct Scene {
    params: Params,
    /// The estimators of `forces`, as built (never used): each call gets a
    /// clone, so its answers do not depend on the calls before it.
    estimators: Mutex<HashMap<(&'static str, Option<u64>), Estimator>>,
}

impl Scene {
    fn of(params: Params) -> Scene {
        Scene {
            params,
            estimators: Mutex::new(HashMap::new()),
        }
    }

    /// A fresh estimator of this scene for `tier` at `pressure`, as `bfp
    /// solve --deflection` makes it.
    fn estimator(&self, tier: Tier, pressure: Option<f64>) -> anyhow::Result<Estimator> {
        let key = (tier.as_str(), pressure.map(f64::to_bits));
        let mut cache = self
            .estimators
            .lock()
            .map_err(|_| anyhow!("a thread panicked"))?;
        if let Some(e) = cache.get(&key) {
            return Ok(e.clone());
        }
        let mut params = cli::with_pressure(self.params.clone(), pressure)?;
        params.tier = tier;
        let e = Estimator::with_options(
            &params,
            Default::default(),
            SolveOptions {
                tolerance: tolerance(),
            },
        )?;
        if cache.len() >= CACHED_ESTIMATORS {
            cache.clear();
        }
        cache.insert(key, e.clone());
        Ok(e)
    }

    fn forces_of(&self, xs: &[f64], tier: Tier, pressure: Option<f64>) -> anyhow::Result<Columns> {
        let mut estimator = self.estimator(tier, pressure)?;
        let mut out = Columns::with_capacity(xs.len());
        for &x in xs {
            out.push(&guard_finite(estimator.estimate(x)));
        }
        Ok(out)
    }
}

#[pymethods]
impl Scene {
    #[new]
    #[pyo3(signature = (**keys))]
    fn new(keys: Option<&Bound<'_, PyDict>>) -> PyResult<Scene> {
        Ok(Scene::of(with_keys(Params::default(), keys)?))
    }

    /// The scene of a ROS 2 params file (its first entry's
    /// ros__parameters, as `bfp --params FILE` reads it), with `keys` set
    /// over it.
    #[staticmethod]
    #[pyo3(signature = (path, **keys))]
    fn from_params_file(path: PathBuf, keys: Option<&Bound<'_, PyDict>>) -> PyResult<Scene> {
        let params = Params::load(&path, Reader::Cli).map_err(|e| value_error(e.into()))?;
        Ok(Scene::of(with_keys(params, keys)?))
    }

    /// The scene a recording stored (what `bfp analyze` re-analyses with),
    /// with `keys` set over it.
    #[staticmethod]
    #[pyo3(signature = (path, **keys))]
    fn from_recording(
        py: Python<'_>,
        path: PathBuf,
        keys: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Scene> {
        let params = py
            .detach(|| -> anyhow::Result<Params> {
                let bag = bfp_force::record::Bag::read(&path)?;
                Ok(bfp_force::tools::analyze::scene_params(&bag, None)?)
            })
            .map_err(value_error)?;
        Ok(Scene::of(with_keys(params, keys)?))
    }

    /// A new scene: this one with `keys` set.
    #[pyo3(signature = (**keys))]
    fn replace(&self, keys: Option<&Bound<'_, PyDict>>) -> PyResult<Scene> {
        Ok(Scene::of(with_keys(self.params.clone(), keys)?))
    }

    /// Every key of the scene and its value (SI units).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for spec in PARAMS {
            match self
                .params
                .get(spec.name)
                .map_err(|e| value_error(e.into()))?
            {
                ParamValue::Double(x) => d.set_item(spec.name, x)?,
                ParamValue::String(s) => d.set_item(spec.name, s)?,
                ParamValue::Bool(b) => d.set_item(spec.name, b)?,
                ParamValue::Integer(i) => d.set_item(spec.name, i)?,
            }
        }
        Ok(d)
    }

    /// The scene as a ROS 2 params file for node `node` (what `bfp
    /// --params` and the node read back).
    #[pyo3(signature = (node = "bfp_force_node"))]
    fn to_yaml(&self, node: &str) -> String {
        self.params.to_yaml(node)
    }

    fn __repr__(&self) -> String {
        let p = &self.params;
        format!(
            "Scene(contact={:?}, cell_radius={:e}, pipette_radius={:e}, contact_radius={:e}, projection_length={:e}, pressure={:e}, ...)",
            p.contact.as_str(),
            p.cell_radius,
            p.pipette_radius,
            p.contact_radius,
            p.projection_length,
            p.pressure
        )
    }

    /// One state, as `bfp solve --json` gives it: for a `force` (N, solved
    /// exactly) or for a measured `deflection` (m; dD + f/k with a series
    /// transducer) through `tier` (None: the scene's `tier`), at `pressure`
    /// (Pa; None: the scene's). The dict has the CLI's keys, SI units, the
    /// calibration uncertainty when the scene sets `*_sigma` keys. A
    /// deflection without a state raises ValueError with the CLI's message.
    #[pyo3(signature = (force = None, deflection = None, tier = Some("exact"), pressure = None))]
    fn solve<'py>(
        &self,
        py: Python<'py>,
        force: Option<f64>,
        deflection: Option<f64>,
        tier: Option<&str>,
        pressure: Option<f64>,
    ) -> PyResult<Bound<'py, PyAny>> {
        self.solve_request(py, force, deflection, tier, pressure, None)
    }

    /// `bfp solve --deflection D --monte-carlo N --seed SEED --json`: the
    /// state at `deflection` through `tier` with the calibration
    /// uncertainty checked by `n` exact solves, the inputs drawn from their
    /// `*_sigma` (the `mc_*` keys beside the linear `force_uncertainty`).
    #[pyo3(signature = (deflection, n, seed = 1, tier = Some("exact"), pressure = None))]
    fn monte_carlo<'py>(
        &self,
        py: Python<'py>,
        deflection: f64,
        n: usize,
        seed: u64,
        tier: Option<&str>,
        pressure: Option<f64>,
    ) -> PyResult<Bound<'py, PyAny>> {
        self.solve_request(py, None, Some(deflection), tier, pressure, Some((n, seed)))
    }

    /// `bfp stiffness --json`: the linear springs at f = 0 (Eq. 29, Eq. 30,
    /// Evans et al. 1995), the reference state, the limits, at `pressure`
    /// (Pa; None: the scene's).
    #[pyo3(signature = (pressure = None))]
    fn stiffness<'py>(
        &self,
        py: Python<'py>,
        pressure: Option<f64>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let v = py
            .detach(|| -> anyhow::Result<Value> {
                let (params, solver) =
                    cli::at_pressure(self.params.clone(), pressure, tolerance())?;
                Ok(serde_json::to_value(cli::stiffness::report(
                    &params, &solver,
                )?)?)
            })
            .map_err(value_error)?;
        from_json(py, &v)
    }

    /// `bfp curve --json`: `points` exact states (a list of dicts, the
    /// linear springs' forces beside each), on a force sweep
    /// `force_from`..`force_to` (N), a sweep of the measured deflection from
    /// 0 to `deflection_to` (m), or without either the scene's default
    /// sweep; at `pressure` (Pa; None: the scene's).
    #[pyo3(signature = (force_from = None, force_to = None, deflection_to = None, points = 50, pressure = None))]
    fn curve<'py>(
        &self,
        py: Python<'py>,
        force_from: Option<f64>,
        force_to: Option<f64>,
        deflection_to: Option<f64>,
        points: usize,
        pressure: Option<f64>,
    ) -> PyResult<Bound<'py, PyAny>> {
        if force_from.is_some() != force_to.is_some() {
            return Err(PyValueError::new_err(
                "a force sweep needs both force_from and force_to",
            ));
        }
        if force_from.is_some() && deflection_to.is_some() {
            return Err(PyValueError::new_err(
                "give a force sweep (force_from, force_to) or deflection_to, not both",
            ));
        }
        let v = py
            .detach(|| -> anyhow::Result<Value> {
                let (_, solver) = cli::at_pressure(self.params.clone(), pressure, tolerance())?;
                let rows = cli::curve::rows(&solver, force_from, force_to, deflection_to, points)?;
                Ok(serde_json::to_value(rows)?)
            })
            .map_err(value_error)?;
        from_json(py, &v)
    }

    /// Forces for many measured deflections (m; dD + f/k with a series
    /// transducer) at once, each as the node answers a piezo sample through
    /// `tier` (the exact tier warm-started from the sample before) at
    /// `pressure` (Pa; None: the scene's). Returns a dict of numpy arrays,
    /// one entry per deflection, the fields of ForceEstimate: `force`,
    /// `deflection` (the cell's dD), `contact_radius`, `stiffness`,
    /// `tension`, `curvature_radius`, `projection_length`, `error_bound`
    /// (relative), `force_error` (N), `force_uncertainty` (N, NaN without
    /// `*_sigma` keys), `valid` (bool), `status` and `tier` (str). A sample
    /// past a limit or not finite raises nothing: its numbers are NaN,
    /// `valid` False and `status` says why, as on the wire. The GIL is
    /// released while it runs.
    #[pyo3(signature = (deflections, tier = "auto", pressure = None))]
    fn forces<'py>(
        &self,
        py: Python<'py>,
        deflections: &Bound<'py, PyAny>,
        tier: &str,
        pressure: Option<f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let tier = tier_of(tier)?;
        let np = py.import("numpy")?;
        let kwargs = PyDict::new(py);
        kwargs.set_item("dtype", np.getattr("float64")?)?;
        let array = np.call_method("ascontiguousarray", (deflections,), Some(&kwargs))?;
        let ndim: usize = array.getattr("ndim")?.extract()?;
        if ndim != 1 {
            return Err(PyValueError::new_err(format!(
                "deflections must be one-dimensional (a sequence or a 1-D array), not {ndim}-D"
            )));
        }
        let array: PyReadonlyArray1<'py, f64> = array.extract()?;
        // A copy: another thread may write to the caller's array while the
        // GIL is released.
        let given = array
            .as_slice()
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        let mut xs: Vec<f64> = column_vec(given.len());
        xs.extend_from_slice(given);
        drop(array);
        let columns = py
            .detach(|| self.forces_of(&xs, tier, pressure))
            .map_err(value_error)?;
        columns.into_dict(py)
    }
}

impl Scene {
    fn solve_request<'py>(
        &self,
        py: Python<'py>,
        force: Option<f64>,
        deflection: Option<f64>,
        tier: Option<&str>,
        pressure: Option<f64>,
        monte_carlo: Option<(usize, u64)>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let tier = tier.map(tier_of).transpose()?;
        let v = py
            .detach(|| -> anyhow::Result<Value> {
                let (params, solver) =
                    cli::at_pressure(self.params.clone(), pressure, tolerance())?;
                let request = cli::solve::Request {
                    force,
                    deflection,
                    tier,
                    monte_carlo,
                    tolerance: tolerance(),
                };
                cli::solve::solve(params, &solver, &request)?.json()
            })
            .map_err(value_error)?;
        from_json(py, &v)
    }
}

/// One recording, by path: a file, or a folder holding exactly one .mcap.
fn one_recording(path: &Path) -> anyhow::Result<PathBuf> {
    let files = cli::analyze::expand(&[path.to_path_buf()], &["mcap"])?;
    match files.as_slice() {
        [one] => Ok(one.clone()),
        many => bail!(
            "{}: {} recordings in the folder; analyze takes one (call it per file)",
            path.display(),
            many.len()
        ),
    }
}

/// `bfp analyze PATH --json`: a recording's forces re-computed through the
/// node's pipeline with `tier` (None: exact), the summary as a dict; with
/// `events`, its contact events (a list of dicts, as `bfp analyze --events
/// --json`): from the recorded estimates when `tier` is None and the bag
/// has them, else from a re-analysis. `params`: a scene file instead of
/// the recording's own.
#[pyfunction]
#[pyo3(signature = (path, tier = None, events = false, params = None))]
fn analyze<'py>(
    py: Python<'py>,
    path: PathBuf,
    tier: Option<String>,
    events: bool,
    params: Option<PathBuf>,
) -> PyResult<Bound<'py, PyAny>> {
    use bfp_force::tools::analyze_batch::{analyze_one, Request};
    let v = py
        .detach(|| -> anyhow::Result<Value> {
            let file = one_recording(&path)?;
            let request = Request {
                params,
                tier,
                events,
                ..Request::default()
            };
            let outcome = analyze_one(&file, &request)?;
            Ok(if events {
                let report = outcome.events.context("events asked for")?;
                serde_json::to_value(bfp_force::tools::analyze_events::records(
                    &report.events,
                    outcome.params.events.clamp_min_duration,
                ))?
            } else {
                serde_json::to_value(outcome.summary.context("a re-analysis")?)?
            })
        })
        .map_err(value_error)?;
    from_json(py, &v)
}

/// One topic's messages as columns.
#[derive(Default)]
struct Topic {
    type_name: String,
    log_time: Vec<u64>,
    /// Field name -> one value per message (decoded types only).
    fields: BTreeMap<String, Vec<Value>>,
}

/// A decoded message's fields, flat: nested messages joined with `.`,
/// the header's `stamp` and `frame_id` by their own names, every
/// builtin_interfaces/Time as float seconds (`Time::to_secs_f64`).
fn flatten(prefix: &str, v: Value, out: &mut Vec<(String, Value)>) {
    use bfp_force::ros::msgs::Time;
    match v {
        Value::Object(m) if m.len() == 2 && m.contains_key("sec") && m.contains_key("nanosec") => {
            let t: Option<Time> = serde_json::from_value(Value::Object(m)).ok();
            out.push((
                prefix.to_string(),
                t.map_or(Value::Null, |t| serde_json::json!(t.to_secs_f64())),
            ));
        }
        Value::Object(m) => {
            for (k, x) in m {
                let name = if prefix.is_empty() || prefix == "header" {
                    k
                } else {
                    format!("{prefix}.{k}")
                };
                flatten(&name, x, out);
            }
        }
        other => out.push((prefix.to_string(), other)),
    }
}

/// A recorded message decoded by the node's own message types, or None for
/// a type this does not decode.
fn decode(type_name: &str, data: &[u8]) -> anyhow::Result<Option<Value>> {
    use bfp_force::ros::msgs::{
        from_cdr, ContactEvent, FluidPressure, ForceEstimate, JointState, RosMessage, Stiffness,
        WrenchStamped,
    };
    fn de<T: serde::de::DeserializeOwned + serde::Serialize>(
        data: &[u8],
        type_name: &str,
    ) -> anyhow::Result<Option<Value>> {
        let m: T =
            from_cdr(data).map_err(|e| anyhow!("a {type_name} message does not decode: {e}"))?;
        Ok(Some(serde_json::to_value(m)?))
    }
    Ok(match type_name {
        t if t == JointState::TYPE_NAME => de::<JointState>(data, t)?,
        t if t == FluidPressure::TYPE_NAME => de::<FluidPressure>(data, t)?,
        t if t == ForceEstimate::TYPE_NAME => {
            let mut v = de::<ForceEstimate>(data, t)?;
            // The status by its name, as Scene.forces gives it.
            if let Some(Value::Object(m)) = v.as_mut() {
                if let Some(code) = m.get("status").and_then(Value::as_u64) {
                    let name = u8::try_from(code)
                        .ok()
                        .and_then(Status::from_code)
                        .map_or_else(|| code.to_string(), |s| s.as_str().to_string());
                    m.insert("status".into(), Value::String(name));
                }
            }
            v
        }
        t if t == WrenchStamped::TYPE_NAME => de::<WrenchStamped>(data, t)?,
        t if t == Stiffness::TYPE_NAME => de::<Stiffness>(data, t)?,
        t if t == ContactEvent::TYPE_NAME => de::<ContactEvent>(data, t)?,
        _ => None,
    })
}

fn read_topics(path: &Path) -> anyhow::Result<BTreeMap<String, Topic>> {
    let bag = bfp_force::record::Bag::read(path)?;
    let mut topics: BTreeMap<String, Topic> = BTreeMap::new();
    for m in &bag.messages {
        let t = topics.entry(m.topic.clone()).or_default();
        t.type_name.clone_from(&m.type_name);
        let index = t.log_time.len();
        t.log_time.push(m.log_time);
        let Some(v) = decode(&m.type_name, &m.data)? else {
            continue;
        };
        let mut flat = Vec::new();
        flatten("", v, &mut flat);
        for (k, x) in flat {
            let column = t.fields.entry(k).or_default();
            // A field first seen late (never: one type per topic) is padded.
            column.resize(index, Value::Null);
            column.push(x);
        }
    }
    Ok(topics)
}

/// One column as a numpy array: bool, int64 (integer fields), float64 (NaN
/// where the message had a non-finite number), str, or the arrays of a
/// field that is one (2-D where every message has the same length, else
/// an object array).
fn column<'py>(py: Python<'py>, values: Vec<Value>) -> PyResult<Bound<'py, PyAny>> {
    let np = py.import("numpy")?;
    if values.iter().all(|v| v.is_boolean()) && !values.is_empty() {
        let b: Vec<bool> = values
            .iter()
            .map(|v| v.as_bool().unwrap_or(false))
            .collect();
        return Ok(PyArray1::from_vec(py, b).into_any());
    }
    if values.iter().all(|v| v.is_i64() || v.is_u64()) && !values.is_empty() {
        let i: Vec<i64> = values
            .iter()
            .map(|v| v.as_i64().unwrap_or(i64::MAX))
            .collect();
        return Ok(PyArray1::from_vec(py, i).into_any());
    }
    if values.iter().all(|v| v.is_number() || v.is_null()) {
        let x: Vec<f64> = values
            .iter()
            .map(|v| v.as_f64().unwrap_or(f64::NAN))
            .collect();
        return Ok(PyArray1::from_vec(py, x).into_any());
    }
    if values.iter().all(|v| v.is_string()) {
        let s: Vec<&str> = values.iter().map(|v| v.as_str().unwrap_or("")).collect();
        return np.call_method1("asarray", (PyList::new(py, s)?, "str"));
    }
    let list = from_json(py, &Value::Array(values))?;
    match np.call_method1("asarray", (&list,)) {
        Ok(a) => Ok(a),
        Err(_) => {
            let a = np.call_method1("empty", (list.len()?, "object"))?;
            for (i, x) in list.try_iter()?.enumerate() {
                a.set_item(i, np.call_method1("asarray", (x?,))?)?;
            }
            Ok(a)
        }
    }
}

/// A recording's topics as arrays: a dict topic -> dict of numpy arrays,
/// one entry per message in log-time order: `log_time` (ns) and, for the
/// node's types (JointState, FluidPressure, ForceEstimate, WrenchStamped,
/// Stiffness, ContactEvent), every field (`stamp` in s, nested fields as
/// `wrench.force.z`, times in s, a ForceEstimate's `status` by name, a
/// JointState's `position` 2-D); `type` names the topic's message type.
/// `pandas.DataFrame(rec["/force/estimate"])` is a table of the estimates
/// (drop `type` first, or take the array keys).
#[pyfunction]
fn read_recording<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let topics = py.detach(|| read_topics(&path)).map_err(value_error)?;
    let out = PyDict::new(py);
    for (name, t) in topics {
        let d = PyDict::new(py);
        d.set_item("type", t.type_name)?;
        let n = t.log_time.len();
        d.set_item("log_time", PyArray1::from_vec(py, t.log_time))?;
        for (k, mut values) in t.fields {
            values.resize(n, Value::Null);
            d.set_item(k, column(py, values)?)?;
        }
        out.set_item(name, d)?;
    }
    Ok(out)
}

/// A Python value of an event as JSON for the CLI's event-file reader:
/// None and NaN as null (an empty field), infinities as text it reads back.
fn event_value(v: &Bound<'_, PyAny>) -> PyResult<Value> {
    if v.is_none() {
        return Ok(Value::Null);
    }
    // numpy's bool (`bool` in numpy 2, `bool_` before) is no Python bool.
    let type_name = v.get_type().name()?;
    if v.is_instance_of::<PyBool>() || type_name == "bool_" || type_name == "bool" {
        return Ok(Value::Bool(v.is_truthy()?));
    }
    if v.is_instance_of::<PyInt>() {
        if let Ok(i) = v.extract::<i64>() {
            return Ok(Value::from(i));
        }
    }
    if v.is_instance_of::<PyString>() {
        return Ok(Value::String(v.extract()?));
    }
    if v.is_instance_of::<PyFloat>() || v.hasattr("__float__")? {
        let x: f64 = v.extract()?;
        return Ok(if x.is_nan() {
            Value::Null
        } else if x.is_infinite() {
            Value::String(if x > 0.0 { "inf" } else { "-inf" }.into())
        } else {
            serde_json::json!(x)
        });
    }
    Ok(Value::String(v.str()?.to_string()))
}

/// `bfp kinetics --json` of events: bond kinetics by likelihood (the
/// rupture-force spectrum's Bell and catch fits, the clamp lifetimes, the
/// adhesion frequency). `events`: a list of dicts or a pandas DataFrame
/// with the columns of `bfp analyze --events` (`analyze(path,
/// events=True)` gives them; SI units, NaN or None where a value does not
/// apply), read by `bfp kinetics`'s own reader; `min_lifetime` (s) the
/// clamp window as `--min-lifetime`; `bootstrap` resamples instead of the
/// profile likelihood's intervals. Returns the report as a dict.
#[pyfunction]
#[pyo3(signature = (events, temperature = 298.15, bootstrap = 0, min_lifetime = None))]
fn kinetics<'py>(
    py: Python<'py>,
    events: &Bound<'py, PyAny>,
    temperature: f64,
    bootstrap: usize,
    min_lifetime: Option<f64>,
) -> PyResult<Bound<'py, PyAny>> {
    use bfp_force::cli::kinetics_input::{events as read_events, json_table, Format};
    use bfp_force::kinetics::{analyze, Event, Options};
    let rows = if events.hasattr("to_dict")? && !events.is_instance_of::<PyDict>() {
        events.call_method1("to_dict", ("records",))?
    } else {
        events.clone()
    };
    let mut array = Vec::new();
    for row in rows.try_iter()? {
        let row = row?;
        let row = row.cast::<PyDict>().map_err(|_| {
            PyValueError::new_err("events: expected a list of dicts or a pandas DataFrame")
        })?;
        let mut o = serde_json::Map::new();
        for (k, v) in row.iter() {
            o.insert(k.str()?.to_string(), event_value(&v)?);
        }
        array.push(Value::Object(o));
    }
    let v = py
        .detach(|| -> anyhow::Result<Value> {
            let text = serde_json::to_string(&Value::Array(array))?;
            let label = Path::new("events");
            let table = json_table(label, &text)?;
            let found = read_events(label, &table, &Format::default(), min_lifetime)?;
            let events: Vec<Event> = found.events;
            // `..Options::default()`: fields added to the options keep
            // their defaults here (the CLI's without their flags).
            #[allow(clippy::needless_update)]
            let options = Options {
                temperature,
                bootstrap,
                ..Options::default()
            };
            let report = analyze(&events, &options)?;
            Ok(serde_json::to_value(&report)?)
        })
        .map_err(value_error)?;
    from_json(py, &v)
}

/// `bfp fit-stiffness INPUT... --json`: the cantilever's stiffness k and
/// every push curve's contact point from CSV files or the node's MCAP
/// recordings, k's 95 % interval; `params` the scene file (default for MCAP:
/// the recording's scene), `sigmas` {input: sigma} as `--sigma`,
/// `beam_length` and `contact_distance` (m) for k at the tip,
/// `deflection_joint` as `--deflection-joint`, `table_target` as
/// `--table-target`.
#[pyfunction]
#[pyo3(signature = (inputs, params = None, sigmas = None, beam_length = None, contact_distance = None, deflection_joint = None, table_target = 1e-9))]
#[allow(clippy::too_many_arguments)]
fn fit_stiffness<'py>(
    py: Python<'py>,
    inputs: &Bound<'py, PyAny>,
    params: Option<PathBuf>,
    sigmas: Option<BTreeMap<String, f64>>,
    beam_length: Option<f64>,
    contact_distance: Option<f64>,
    deflection_joint: Option<String>,
    table_target: f64,
) -> PyResult<Bound<'py, PyAny>> {
    let inputs: Vec<PathBuf> = match inputs.extract::<PathBuf>() {
        Ok(one) if !inputs.is_instance_of::<PyList>() => vec![one],
        _ => inputs.extract()?,
    };
    if beam_length.is_some() != contact_distance.is_some() {
        return Err(PyValueError::new_err(
            "k at the tip needs both beam_length and contact_distance",
        ));
    }
    let args = cli::fit_stiffness::FitStiffnessArgs {
        inputs,
        params,
        json: true,
        plot: None,
        beam_length,
        contact_distance,
        deflection_joint,
        sigmas: sigmas
            .unwrap_or_default()
            .iter()
            .map(|(k, s)| format!("{k}={s:e}"))
            .collect(),
        table_target,
    };
    let v = py
        .detach(|| cli::fit_stiffness::fit(&args)?.json())
        .map_err(value_error)?;
    from_json(py, &v)
}

/// Calibrated forces from pipette-aspirated membrane force probes (the
/// biomembrane force probe, BFP): the exact nonlinear model of the paper,
/// its tiers, recordings and bond kinetics, each answer the `bfp` CLI's
/// own (the same Rust code). SI units throughout.
#[pymodule]
#[pyo3(name = "bfp_force")]
fn bfp_force_py(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<Scene>()?;
    m.add_function(wrap_pyfunction!(analyze, m)?)?;
    m.add_function(wrap_pyfunction!(read_recording, m)?)?;
    m.add_function(wrap_pyfunction!(kinetics, m)?)?;
    m.add_function(wrap_pyfunction!(fit_stiffness, m)?)?;
    Ok(())
}
