//! Python values to and from the crates' types.
//!
//! One path for every structured value, so that Python never re-types a Rust
//! struct: a dict goes through `json.dumps` into the crate's own serde
//! parsing (strict, unknown keys are errors), and a Rust value comes back
//! through `serde_json` and `json.loads`. Numbers in bulk go through numpy.

use boat_dynamics::{BoatParams, CurrentField, ModelError};
use boat_sqp::{PlanError, Scenario, SolverSettings};
use numpy::ndarray::Array2;
use numpy::{AllowTypeChange, IntoPyArray, PyArray2, PyArrayLikeDyn};
use pyo3::exceptions::{PyOverflowError, PyTypeError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyFloat, PyList, PyString, PyTuple};
use serde::{de::DeserializeOwned, Serialize};

use crate::errors::{model_error, plan_error, ScenarioError, SolverError};

/// An array argument: anything `numpy.asarray(x, dtype=float)` accepts.
pub(crate) type ArrayArg<'py> = PyArrayLikeDyn<'py, f64, AllowTypeChange>;

/// `json.dumps`' fallback for what it cannot serialize: numpy arrays and scalars.
#[pyfunction]
fn json_default<'py>(obj: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    if obj.hasattr("tolist")? {
        return obj.call_method0("tolist");
    }
    Err(PyTypeError::new_err(format!(
        "Object of type {} is not JSON serializable",
        obj.get_type().name()?
    )))
}

/// Deepest nesting `find_nonfinite` looks into, and the most values it
/// visits: the scenario format nests a few levels, and a cyclic or very
/// deep value (which `json.dumps` has already refused) would otherwise
/// overflow the stack, or with two self-references take 2^64 paths.
const MAX_DEPTH: usize = 64;
const MAX_VISITS: usize = 1_000_000;

/// The first non-finite float inside `obj`, with its path (`start[2]`, `boat.mass`).
fn find_nonfinite(obj: &Bound<'_, PyAny>, path: &str) -> PyResult<Option<(String, f64)>> {
    let mut visits = MAX_VISITS;
    find_nonfinite_within(obj, path, MAX_DEPTH, &mut visits)
}

fn find_nonfinite_within(
    obj: &Bound<'_, PyAny>,
    path: &str,
    depth: usize,
    visits: &mut usize,
) -> PyResult<Option<(String, f64)>> {
    if depth == 0 || *visits == 0 {
        return Ok(None);
    }
    *visits -= 1;
    let mut inner =
        |v: &Bound<'_, PyAny>, p: &str| find_nonfinite_within(v, p, depth - 1, &mut *visits);
    if let Ok(d) = obj.cast::<PyDict>() {
        for (k, v) in d.iter() {
            let key = k.str()?.to_string();
            let p = if path.is_empty() {
                key
            } else {
                format!("{path}.{key}")
            };
            if let Some(hit) = inner(&v, &p)? {
                return Ok(Some(hit));
            }
        }
    } else if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        for (i, v) in obj.try_iter()?.enumerate() {
            if let Some(hit) = inner(&v?, &format!("{path}[{i}]"))? {
                return Ok(Some(hit));
            }
        }
    } else if let Ok(f) = obj.cast::<PyFloat>() {
        let v = f.value();
        if !v.is_finite() {
            return Ok(Some((path.to_string(), v)));
        }
    } else if obj.hasattr("tolist")? && !obj.is_instance_of::<PyString>() {
        let plain = obj.call_method0("tolist")?;
        if !plain.is(obj) {
            return inner(&plain, path);
        }
    }
    Ok(None)
}

/// JSON text of a Python value; `what` names it in errors (`boat`, `solver.penalty`).
///
/// JSON has no NaN or infinity, so a non-finite number is reported here,
/// with its path, as the crates would report it.
pub(crate) fn json_text(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<String> {
    let py = obj.py();
    let kwargs = PyDict::new(py);
    kwargs.set_item("allow_nan", false)?;
    kwargs.set_item("default", wrap_pyfunction!(json_default, py)?)?;
    match py
        .import("json")?
        .call_method("dumps", (obj,), Some(&kwargs))
    {
        Ok(text) => text.extract(),
        Err(err) => {
            if let Some((path, value)) = find_nonfinite(obj, what)? {
                let field = if path.is_empty() {
                    "value".into()
                } else {
                    path
                };
                return Err(model_error(
                    py,
                    &ModelError::invalid(&field, boat_dynamics::number(value), "must be finite"),
                ));
            }
            let name = if what.is_empty() { "scenario" } else { what };
            Err(ScenarioError::new_err(format!("{name}: {}", err.value(py))))
        }
    }
}

/// Python value of a serde value, through JSON.
pub(crate) fn to_py<'py>(py: Python<'py>, value: &impl Serialize) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(value).map_err(|e| SolverError::new_err(e.to_string()))?;
    py.import("json")?.call_method1("loads", (text,))
}

/// Parse JSON text strictly (`boat_sqp::json::parse_strict`: no unknown
/// keys, no array for an object); on failure, the path of the bad value
/// (`horizon.dt`, empty at the top level) and serde's message.
fn parse_at<T: DeserializeOwned + Serialize>(text: &str) -> Result<T, (String, String)> {
    boat_sqp::json::parse_strict(text).map_err(|f| (f.path, f.message))
}

/// Parse JSON text strictly, naming the path of a bad value
/// (`horizon.dt: invalid type: string "fast", expected f64`).
pub(crate) fn parse<T: DeserializeOwned + Serialize>(text: &str) -> Result<T, String> {
    parse_at(text).map_err(|(path, msg)| {
        if path.is_empty() {
            msg
        } else {
            format!("{path}: {msg}")
        }
    })
}

/// Parse the JSON text of the argument `what`, naming the path of a bad
/// value inside it (`noise.sigma: ...`, or `noise: ...` for the whole).
pub(crate) fn parse_within<T: DeserializeOwned + Serialize>(
    text: &str,
    what: &str,
) -> Result<T, String> {
    parse_at(text).map_err(|(path, msg)| {
        if path.is_empty() {
            format!("{what}: {msg}")
        } else {
            format!("{what}.{path}: {msg}")
        }
    })
}

/// serde_json ends its messages with the position, which means nothing for
/// text that `json.dumps` made from a dict: drop it there.
fn without_position(msg: &str) -> &str {
    match msg.rfind(" at line ") {
        Some(i) if msg[i..].contains(" column ") => &msg[..i],
        _ => msg,
    }
}

/// The exception for an error of `Scenario::from_json`/`from_file`: a parse
/// error is re-parsed to name the path of the bad value (set as `field`).
fn scenario_error(py: Python<'_>, err: PlanError, text: Option<&str>, from_dict: bool) -> PyErr {
    let PlanError::Parse(fallback) = err else {
        return plan_error(py, err);
    };
    let (path, msg) = match text.map(parse_at::<Scenario>) {
        Some(Err(detail)) => detail,
        _ => (String::new(), fallback),
    };
    let msg = if from_dict {
        without_position(&msg)
    } else {
        &msg
    };
    if path.is_empty() {
        return ScenarioError::new_err(format!("cannot parse scenario: {msg}"));
    }
    let e = ScenarioError::new_err(format!("cannot parse scenario: {path}: {msg}"));
    // A fresh exception instance takes attributes; the message names the path anyway.
    let _ = e.value(py).setattr("field", path);
    e
}

/// A scenario from JSON text (the file format), validated.
pub(crate) fn scenario_from_json(
    py: Python<'_>,
    text: &str,
    from_dict: bool,
) -> PyResult<Scenario> {
    Scenario::from_json(text).map_err(|e| scenario_error(py, e, Some(text), from_dict))
}

/// A scenario from a dict in the file format, validated.
pub(crate) fn scenario_from_dict(obj: &Bound<'_, PyAny>) -> PyResult<Scenario> {
    if !obj.is_instance_of::<PyDict>() {
        return Err(PyTypeError::new_err(format!(
            "a scenario dict is expected, not {}",
            obj.get_type().name()?
        )));
    }
    scenario_from_json(obj.py(), &json_text(obj, "")?, true)
}

/// A scenario from a file, validated.
pub(crate) fn scenario_from_file(py: Python<'_>, path: &std::path::Path) -> PyResult<Scenario> {
    Scenario::from_file(path).map_err(|e| {
        let text = std::fs::read_to_string(path).ok();
        scenario_error(py, e, text.as_deref(), false)
    })
}

/// A serde struct from an optional dict argument (`boat=`, `current=`), `None` giving the default.
fn struct_arg<T: DeserializeOwned + Serialize + Default>(
    obj: Option<&Bound<'_, PyAny>>,
    what: &str,
) -> PyResult<T> {
    match obj {
        None => Ok(T::default()),
        Some(o) if o.is_none() => Ok(T::default()),
        Some(o) => {
            if !o.is_instance_of::<PyDict>() {
                return Err(PyTypeError::new_err(format!(
                    "{what} must be a dict in the scenario format, not {}",
                    o.get_type().name()?
                )));
            }
            parse(&json_text(o, what)?).map_err(|msg| {
                ScenarioError::new_err(format!("cannot parse {what}: {}", without_position(&msg)))
            })
        }
    }
}

/// Boat parameters from a dict (missing keys take Table I values), validated.
pub(crate) fn boat_arg(py: Python<'_>, obj: Option<&Bound<'_, PyAny>>) -> PyResult<BoatParams> {
    let boat: BoatParams = struct_arg(obj, "boat")?;
    boat.validate()
        .map_err(|e| model_error(py, &e.within("boat")))?;
    Ok(boat)
}

/// A current field from a dict (`{"kind": ...}`), `None` being still water, validated.
pub(crate) fn current_arg(
    py: Python<'_>,
    obj: Option<&Bound<'_, PyAny>>,
) -> PyResult<CurrentField> {
    let current: CurrentField = struct_arg(obj, "current")?;
    current.validate().map_err(|e| model_error(py, &e))?;
    Ok(current)
}

/// Overlay keyword settings on a scenario's solver settings. Each key is
/// checked on its own so that an error names it; the crate's serde parsing
/// rejects unknown keys and wrong types, `validate()` the ranges.
pub(crate) fn apply_settings(
    py: Python<'_>,
    settings: &mut SolverSettings,
    overrides: &[(String, Bound<'_, PyAny>)],
) -> PyResult<()> {
    if overrides.is_empty() {
        return Ok(());
    }
    let mut merged = match serde_json::to_value(&*settings) {
        Ok(serde_json::Value::Object(m)) => m,
        _ => {
            return Err(SolverError::new_err(
                "solver settings do not serialize to an object",
            ))
        }
    };
    for (key, value) in overrides {
        let text = json_text(value, &format!("solver.{key}"))?;
        let parsed: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| SolverError::new_err(e.to_string()))?;
        let mut probe = serde_json::Map::new();
        probe.insert(key.clone(), parsed.clone());
        if let Err(e) = serde_json::from_value::<SolverSettings>(serde_json::Value::Object(probe)) {
            let err = ScenarioError::new_err(format!("invalid setting {key} = {text}: {e}"));
            let exc = err.value(py);
            exc.setattr("field", format!("solver.{key}"))?;
            exc.setattr("value", text)?;
            return Err(err);
        }
        merged.insert(key.clone(), parsed);
    }
    *settings = serde_json::from_value(serde_json::Value::Object(merged))
        .map_err(|e| ScenarioError::new_err(format!("invalid settings: {e}")))?;
    settings.validate().map_err(|e| plan_error(py, e))
}

/// `(6,)` or `(151, 6)`, as Python prints a shape.
pub(crate) fn shape_text(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|d| d.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

fn shape_error(name: &str, expected: &str, actual: &[usize]) -> PyErr {
    ScenarioError::new_err(format!(
        "{name}: expected an array of shape {expected}, got shape {}",
        shape_text(actual)
    ))
}

/// A vector of exactly `N` numbers.
pub(crate) fn vector<const N: usize>(a: &ArrayArg<'_>, name: &str) -> PyResult<[f64; N]> {
    let v = a.as_array();
    if v.shape() != [N] {
        return Err(shape_error(name, &format!("({N},)"), v.shape()));
    }
    let mut out = [0.0; N];
    for (o, x) in out.iter_mut().zip(v.iter()) {
        *o = *x;
    }
    Ok(out)
}

/// Rows of `C` numbers, `rows` of them when given (an empty sequence is zero rows).
pub(crate) fn matrix<const C: usize>(
    a: &ArrayArg<'_>,
    name: &str,
    rows: Option<usize>,
) -> PyResult<Vec<[f64; C]>> {
    let v = a.as_array();
    let shape = v.shape();
    let empty = shape == [0] && rows.is_none_or(|r| r == 0);
    if empty {
        return Ok(Vec::new());
    }
    let ok = shape.len() == 2 && shape[1] == C && rows.is_none_or(|r| shape[0] == r);
    if !ok {
        let expected = match rows {
            Some(r) => format!("({r}, {C})"),
            None => format!("(N, {C})"),
        };
        return Err(shape_error(name, &expected, shape));
    }
    Ok(v.outer_iter()
        .map(|row| {
            let mut out = [0.0; C];
            for (o, x) in out.iter_mut().zip(row.iter()) {
                *o = *x;
            }
            out
        })
        .collect())
}

/// A `(rows, C)` numpy array.
pub(crate) fn rows_to_numpy<'py, const C: usize>(
    py: Python<'py>,
    rows: &[[f64; C]],
) -> Bound<'py, PyArray2<f64>> {
    let flat: Vec<f64> = rows.iter().flatten().copied().collect();
    Array2::from_shape_vec((rows.len(), C), flat)
        .expect("rows of C numbers fill a (rows, C) array")
        .into_pyarray(py)
}

/// A whole-number argument as Python gave it (`seed=`, `threads=`,
/// `runs=`, `substeps=`): pyo3's own conversion raises an OverflowError
/// that names neither the argument nor the value for an int that does not
/// fit, and for a negative one given to an unsigned type.
pub(crate) struct Int {
    /// The value, when it fits in an i128.
    value: Option<i128>,
    /// Python's digits, for the error.
    text: String,
}

impl<'a, 'py> FromPyObject<'a, 'py> for Int {
    type Error = PyErr;

    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        let value = match obj.extract::<i128>() {
            Ok(v) => Some(v),
            Err(e) if e.is_instance_of::<PyOverflowError>(obj.py()) => None,
            Err(e) => return Err(e),
        };
        Ok(Int {
            value,
            text: obj.str()?.to_string(),
        })
    }
}

impl Int {
    /// The value as a `T` within `lo..=hi`, or a ScenarioError naming
    /// `field` and the value.
    pub(crate) fn within<T>(&self, py: Python<'_>, field: &str, lo: T, hi: T) -> PyResult<T>
    where
        T: TryFrom<i128> + PartialOrd + std::fmt::Display + Copy,
    {
        match self.value.and_then(|v| T::try_from(v).ok()) {
            Some(v) if v >= lo && v <= hi => Ok(v),
            _ => Err(plan_error(
                py,
                PlanError::invalid(field, &self.text, &format!("must be within {lo} ..= {hi}")),
            )),
        }
    }
}
