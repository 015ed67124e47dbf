//! Python values to and from the core's serde documents, without JSON text.
//!
//! In: the Python objects are walked once into a `serde_json::Value` tree
//! (an in-memory value, never encoded), which the documents deserialise
//! from. The tree has exactly the JSON data model the HTTP service accepts,
//! so a window validates the same from Python as over HTTP: `True` is not
//! the integer 1, `"yes"` is not a boolean, and a NaN or infinity is refused
//! at its path instead of travelling on. `serde_path_to_error` names the
//! offending field (`limits.min_length`, `static_obstacles[3].radius`).
//! numpy arrays and scalars, dataclasses and other mappings are accepted
//! wherever a list, number or object is.
//!
//! Out: the answer documents go through the same value tree to dicts,
//! lists, floats and strings, so `to_dict()` gives exactly what the service
//! sends (a non-finite number, which no answer should hold, becomes `None`,
//! as JSON's null).

use crate::errors;
use planner::api;
use planner::error::invalid;
use planner::PlanError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyMapping, PyString, PyTuple};
use serde::{Deserialize, Serialize};
use serde_json::{Map, Number, Value};

/// How deep a document may nest; deeper input is refused, not recursed.
const MAX_DEPTH: usize = 16;

/// Deserialises a document, naming the path of the offending field.
pub fn document<T: for<'de> Deserialize<'de>>(value: &Bound<'_, PyAny>) -> PyResult<T> {
    let py = value.py();
    let tree = to_value(value, "", 0).map_err(|e| errors::to_py(py, e))?;
    serde_path_to_error::deserialize(tree).map_err(|e| errors::to_py(py, api::at_path(&e)))
}

/// A Python value as the value tree the documents read, for documents
/// that the core splits before parsing (the fleet's).
pub fn tree(value: &Bound<'_, PyAny>) -> PyResult<Value> {
    to_value(value, "", 0).map_err(|e| errors::to_py(value.py(), e))
}

/// The field name of `path` for an error ("body" at the top).
fn field_of(path: &str) -> String {
    if path.is_empty() {
        "body".into()
    } else {
        path.into()
    }
}

fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.into()
    } else {
        format!("{path}.{key}")
    }
}

/// One Python value as a value tree; `path` names it in errors.
fn to_value(obj: &Bound<'_, PyAny>, path: &str, depth: usize) -> Result<Value, PlanError> {
    if depth > MAX_DEPTH {
        return Err(invalid(field_of(path), "nested too deeply"));
    }
    if obj.is_none() {
        return Ok(Value::Null);
    }
    if let Ok(b) = obj.cast::<PyBool>() {
        return Ok(Value::Bool(b.is_true()));
    }
    if obj.is_instance_of::<PyInt>() {
        return integer(obj, path);
    }
    if let Ok(f) = obj.cast::<PyFloat>() {
        return number(f.value(), path);
    }
    if let Ok(s) = obj.cast::<PyString>() {
        return Ok(Value::String(s.to_string()));
    }
    if let Ok(d) = obj.cast::<PyDict>() {
        return mapping(d.items().iter(), path, depth);
    }
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        return sequence(obj, path, depth);
    }
    foreign(obj, path, depth)
}

/// numpy arrays and scalars, dataclasses and other mappings.
fn foreign(obj: &Bound<'_, PyAny>, path: &str, depth: usize) -> Result<Value, PlanError> {
    let type_name = obj
        .get_type()
        .fully_qualified_name()
        .map(|n| n.to_string())
        .unwrap_or_default();
    let call = |method: &str| {
        obj.call_method0(method)
            .map_err(|e| invalid(field_of(path), e.to_string()))
    };
    if type_name == "numpy.ndarray" {
        return to_value(&call("tolist")?, path, depth);
    }
    if type_name.starts_with("numpy.") && obj.hasattr("item").unwrap_or(false) {
        return to_value(&call("item")?, path, depth);
    }
    if obj.hasattr("__dataclass_fields__").unwrap_or(false)
        && !obj.is_instance_of::<pyo3::types::PyType>()
    {
        return dataclass(obj, path, depth);
    }
    if let Ok(m) = obj.cast::<PyMapping>() {
        let items = m
            .items()
            .map_err(|e| invalid(field_of(path), e.to_string()))?;
        return mapping(items.iter(), path, depth);
    }
    Err(invalid(
        field_of(path),
        format!("values of type {type_name} are not accepted"),
    ))
}

fn integer(obj: &Bound<'_, PyAny>, path: &str) -> Result<Value, PlanError> {
    if let Ok(i) = obj.extract::<i64>() {
        return Ok(Value::Number(i.into()));
    }
    if let Ok(u) = obj.extract::<u64>() {
        return Ok(Value::Number(u.into()));
    }
    Err(invalid(field_of(path), "integer out of range"))
}

fn number(x: f64, path: &str) -> Result<Value, PlanError> {
    Number::from_f64(x).map(Value::Number).ok_or_else(|| {
        invalid(
            field_of(path),
            "numbers must be finite (no NaN or infinity)",
        )
    })
}

fn sequence(obj: &Bound<'_, PyAny>, path: &str, depth: usize) -> Result<Value, PlanError> {
    let mut out = Vec::new();
    let items = obj
        .try_iter()
        .map_err(|e| invalid(field_of(path), e.to_string()))?;
    for (i, item) in items.enumerate() {
        let item = item.map_err(|e| invalid(field_of(path), e.to_string()))?;
        out.push(to_value(&item, &format!("{path}[{i}]"), depth + 1)?);
    }
    Ok(Value::Array(out))
}

fn mapping<'py>(
    items: impl Iterator<Item = Bound<'py, PyAny>>,
    path: &str,
    depth: usize,
) -> Result<Value, PlanError> {
    let mut out = Map::new();
    for pair in items {
        let (key, value): (Bound<'py, PyAny>, Bound<'py, PyAny>) = pair
            .extract()
            .map_err(|e: PyErr| invalid(field_of(path), e.to_string()))?;
        let Ok(key) = key.extract::<String>() else {
            return Err(invalid(field_of(path), "keys must be strings"));
        };
        let value = to_value(&value, &join(path, &key), depth + 1)?;
        out.insert(key, value);
    }
    Ok(Value::Object(out))
}

fn dataclass(obj: &Bound<'_, PyAny>, path: &str, depth: usize) -> Result<Value, PlanError> {
    let fail = |e: PyErr| invalid(field_of(path), e.to_string());
    let fields = obj.getattr("__dataclass_fields__").map_err(fail)?;
    let mut out = Map::new();
    for name in fields.try_iter().map_err(fail)? {
        let name: String = name.and_then(|n| n.extract()).map_err(fail)?;
        let value = obj.getattr(name.as_str()).map_err(fail)?;
        let value = to_value(&value, &join(path, &name), depth + 1)?;
        out.insert(name, value);
    }
    Ok(Value::Object(out))
}

/// A document as plain Python values (dicts, lists, floats, strings).
pub fn to_python<'py, T: Serialize>(py: Python<'py>, value: &T) -> PyResult<Bound<'py, PyAny>> {
    let tree = serde_json::to_value(value).map_err(|e| {
        errors::to_py(
            py,
            PlanError::Solver {
                reason: format!("could not convert the answer: {e}"),
            },
        )
    })?;
    from_value(py, &tree)
}

fn from_value<'py>(py: Python<'py>, value: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match value {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => PyBool::new(py, *b).to_owned().into_any(),
        Value::Number(n) => match (n.as_u64(), n.as_i64()) {
            (Some(u), _) => u.into_pyobject(py)?.into_any(),
            (None, Some(i)) => i.into_pyobject(py)?.into_any(),
            _ => PyFloat::new(py, n.as_f64().unwrap_or(f64::NAN)).into_any(),
        },
        Value::String(s) => PyString::new(py, s).into_any(),
        Value::Array(items) => {
            let list = PyList::empty(py);
            for item in items {
                list.append(from_value(py, item)?)?;
            }
            list.into_any()
        }
        Value::Object(map) => {
            let dict = PyDict::new(py);
            for (k, v) in map {
                dict.set_item(k, from_value(py, v)?)?;
            }
            dict.into_any()
        }
    })
}
