//! Configs between Python and TOML: a dict becomes TOML text that goes
//! through the same parser and checks as a file; a TOML file becomes a dict.

use crate::errors::{input_error, Origin};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use std::path::PathBuf;

/// A config's text and where it came from.
pub struct Source {
    /// The TOML text.
    pub text: String,
    /// The file or the dict it was read from.
    pub origin: Origin,
}

/// The config `config`: a path (str or os.PathLike) of a TOML file, or a
/// dict with the TOML's keys.
pub fn source_of(py: Python<'_>, config: &Bound<'_, PyAny>) -> PyResult<Source> {
    if let Ok(dict) = config.cast::<PyDict>() {
        let value = to_toml(py, dict.as_any(), "")?;
        let text = toml::to_string(&value).map_err(|e| {
            input_error(
                py,
                &format!("the config dict cannot be written as TOML: {e}"),
            )
        })?;
        return Ok(Source {
            text,
            origin: Origin::Dict,
        });
    }
    let path: PathBuf = config.extract().map_err(|_| {
        input_error(
            py,
            &format!(
                "config must be a path of a TOML file or a dict, not {}",
                config
                    .get_type()
                    .name()
                    .map_or_else(|_| "?".into(), |n| n.to_string())
            ),
        )
    })?;
    let text = gearsim::config::read_config_text(&path).map_err(|e| {
        input_error(
            py,
            &format!("{}: cannot read the config file: {e}", path.display()),
        )
    })?;
    Ok(Source {
        text,
        origin: Origin::File(path),
    })
}

/// A Python value (dict, list, tuple, str, bool, int, float) as a TOML
/// value; `key` names it in errors.
fn to_toml(py: Python<'_>, value: &Bound<'_, PyAny>, key: &str) -> PyResult<toml::Value> {
    let refuse = |what: String| input_error(py, &format!("config key {key:?}: {what}"));
    if let Ok(dict) = value.cast::<PyDict>() {
        let mut table = toml::map::Map::new();
        for (k, v) in dict.iter() {
            let name: String = k
                .extract()
                .map_err(|_| refuse(format!("the key {k} is not a str")))?;
            let path = if key.is_empty() {
                name.clone()
            } else {
                format!("{key}.{name}")
            };
            table.insert(name, to_toml(py, &v, &path)?);
        }
        return Ok(toml::Value::Table(table));
    }
    if value.is_instance_of::<PyList>() || value.is_instance_of::<PyTuple>() {
        let items: Vec<Bound<'_, PyAny>> = value.try_iter()?.collect::<PyResult<_>>()?;
        let array = items
            .iter()
            .enumerate()
            .map(|(i, v)| to_toml(py, v, &format!("{key}[{i}]")))
            .collect::<PyResult<_>>()?;
        return Ok(toml::Value::Array(array));
    }
    if value.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(value.extract()?));
    }
    if value.is_instance_of::<PyInt>() {
        let i: i64 = value
            .extract()
            .map_err(|_| refuse(format!("{value} does not fit a 64-bit integer")))?;
        return Ok(toml::Value::Integer(i));
    }
    if value.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(value.extract()?));
    }
    if value.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(value.extract()?));
    }
    // numpy scalars and the like: by their float or int value
    if let Ok(i) = value
        .call_method0("__index__")
        .and_then(|i| i.extract::<i64>())
    {
        return Ok(toml::Value::Integer(i));
    }
    if let Ok(x) = value
        .call_method0("__float__")
        .and_then(|x| x.extract::<f64>())
    {
        return Ok(toml::Value::Float(x));
    }
    Err(refuse(format!(
        "a {} is not a TOML value (use dict, list, str, bool, int or float)",
        value
            .get_type()
            .name()
            .map_or_else(|_| "?".into(), |n| n.to_string())
    )))
}

/// A TOML value as a Python object (tables as dicts in the text's order).
pub fn to_python(py: Python<'_>, value: &toml::Value) -> PyResult<Py<PyAny>> {
    Ok(match value {
        toml::Value::String(s) => s.into_pyobject(py)?.into_any().unbind(),
        toml::Value::Integer(i) => i.into_pyobject(py)?.into_any().unbind(),
        toml::Value::Float(x) => x.into_pyobject(py)?.into_any().unbind(),
        toml::Value::Boolean(b) => b.into_pyobject(py)?.to_owned().into_any().unbind(),
        toml::Value::Datetime(d) => d.to_string().into_pyobject(py)?.into_any().unbind(),
        toml::Value::Array(items) => {
            let list = PyList::empty(py);
            for item in items {
                list.append(to_python(py, item)?)?;
            }
            list.into_any().unbind()
        }
        toml::Value::Table(table) => {
            let dict = PyDict::new(py);
            for (k, v) in table {
                dict.set_item(k, to_python(py, v)?)?;
            }
            dict.into_any().unbind()
        }
    })
}

/// A whole-number argument of the Python API: its name, its range and
/// what to pass instead.
pub struct WholeArg {
    /// The Python argument's name.
    pub name: &'static str,
    /// Its smallest value.
    pub min: u64,
    /// Its largest value.
    pub max: u64,
    /// The fix of a value outside the range.
    pub fix: &'static str,
}

/// An optional whole-number argument: `None` for None, else [`whole_arg`].
pub fn optional_whole_arg(
    py: Python<'_>,
    value: Option<&Bound<'_, PyAny>>,
    arg: &WholeArg,
) -> PyResult<Option<u64>> {
    match value.filter(|v| !v.is_none()) {
        Some(v) => whole_arg(py, v, arg).map(Some),
        None => Ok(None),
    }
}

/// The argument `value` as a whole number of the range of `arg`: a
/// negative, too large or not whole value (`members=-1`) is a
/// `gearsim.ConfigError` naming it, where PyO3 would raise a bare
/// OverflowError or TypeError.
pub fn whole_arg(py: Python<'_>, value: &Bound<'_, PyAny>, arg: &WholeArg) -> PyResult<u64> {
    match value.extract::<u64>() {
        Ok(n) if (arg.min..=arg.max).contains(&n) => Ok(n),
        _ => {
            let shown = value
                .repr()
                .map_or_else(|_| "?".to_owned(), |r| r.to_string());
            Err(input_error(
                py,
                &format!(
                    "{name}={shown}: {name} must be a whole number from {} to {}; {}",
                    arg.min,
                    arg.max,
                    arg.fix,
                    name = arg.name
                ),
            ))
        }
    }
}
