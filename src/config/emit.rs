//! Writes a config back as TOML: keys in the order the structs declare them,
//! floats in their shortest round-trip form (`2e-7`, not `0.0000002`), tables
//! of plain values inline (`torque1_nm = { mean = 0.0, ... }`).

use super::source::{key_tree, Located, Node};
use serde::Serialize;
use std::fmt::Write as _;
use toml::{Table, Value};

/// `value` as a TOML document.
pub(super) fn to_toml<T: Serialize>(value: &T) -> Result<String, toml::ser::Error> {
    // toml's own output keeps the declared key order, which `toml::Table`
    // (sorted) loses: read that order back from it, and the values from the table.
    let plain = toml::to_string(value)?;
    let Ok(table) = plain.parse::<Table>() else {
        return Ok(plain);
    };
    let order: Option<Located<Node>> = key_tree(&plain);
    let mut out = String::new();
    section(&mut out, &[], &table, order.as_ref().map(|o| &o.value));
    Ok(out)
}

/// Appends the table at `path` (the document root when empty): its plain
/// entries, then its sub-tables that hold tables as `[path.key]` sections.
fn section(out: &mut String, path: &[&str], table: &Table, order: Option<&Node>) {
    let keys = ordered_keys(table, order);
    let is_section = |value: &Value| match value {
        Value::Table(t) => path.is_empty() || t.values().any(Value::is_table),
        _ => false,
    };
    if !path.is_empty() {
        let header: Vec<String> = path.iter().map(|k| key(k)).collect();
        let _ = writeln!(out, "[{}]", header.join("."));
    }
    for (k, v, o) in keys.iter().filter(|(_, v, _)| !is_section(v)) {
        let _ = writeln!(out, "{} = {}", key(k), inline(v, *o));
    }
    for (k, v, o) in keys.iter().filter(|(_, v, _)| is_section(v)) {
        if let Value::Table(t) = v {
            if !out.is_empty() {
                out.push('\n');
            }
            let mut sub = path.to_vec();
            sub.push(k);
            section(out, &sub, t, *o);
        }
    }
}

/// A key, its value and the node giving the order of the value's own entries.
type Entry<'a> = (&'a str, &'a Value, Option<&'a Node>);

/// The entries of `table` in the order of `order` (then any others, sorted),
/// each with its own order node.
fn ordered_keys<'a>(table: &'a Table, order: Option<&'a Node>) -> Vec<Entry<'a>> {
    let mut keys: Vec<Entry<'a>> = Vec::with_capacity(table.len());
    if let Some(Node::Table(entries)) = order {
        for (k, v) in entries {
            if let Some((name, value)) = table.get_key_value(&k.value) {
                keys.push((name, value, Some(&v.value)));
            }
        }
    }
    for (name, value) in table {
        if !keys.iter().any(|(k, _, _)| *k == name) {
            keys.push((name, value, None));
        }
    }
    keys
}

/// A value on one line.
fn inline(value: &Value, order: Option<&Node>) -> String {
    match value {
        Value::Float(x) => float(*x),
        Value::Array(items) => {
            let orders: Vec<Option<&Node>> = match order {
                Some(Node::Array(o)) => o.iter().map(|n| Some(&n.value)).collect(),
                _ => Vec::new(),
            };
            let items: Vec<String> = items
                .iter()
                .enumerate()
                .map(|(i, v)| inline(v, orders.get(i).copied().flatten()))
                .collect();
            format!("[{}]", items.join(", "))
        }
        Value::Table(table) if table.is_empty() => "{}".to_owned(),
        Value::Table(table) => {
            let keys = ordered_keys(table, order);
            let entries: Vec<String> = keys
                .iter()
                .map(|(k, v, o)| format!("{} = {}", key(k), inline(v, *o)))
                .collect();
            format!("{{ {} }}", entries.join(", "))
        }
        other => other.to_string(),
    }
}

/// A float as TOML: `nan`, `inf`, `-inf`, or Rust's shortest round-trip form
/// (`2e-7`, `0.05`, `206800.0`), which is always a valid TOML float.
pub(super) fn float(x: f64) -> String {
    if x.is_nan() {
        "nan".to_owned()
    } else if x.is_infinite() {
        if x > 0.0 { "inf" } else { "-inf" }.to_owned()
    } else {
        format!("{x:?}")
    }
}

/// A key, bare when TOML allows it, else quoted.
fn key(k: &str) -> String {
    let bare = !k.is_empty()
        && k.chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
    if bare {
        k.to_owned()
    } else {
        Value::String(k.to_owned()).to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floats_are_short_and_valid_toml() {
        for x in [2e-7, 0.05, 206800.0, 1e16, 1e300, 5e-324, -0.0, 1.0] {
            let s = float(x);
            let back: Table = format!("x = {s}").parse().unwrap();
            assert_eq!(back["x"].as_float(), Some(x), "{s}");
        }
        assert_eq!(float(2e-7), "2e-7");
        assert_eq!(float(f64::NAN), "nan");
        assert_eq!(float(f64::NEG_INFINITY), "-inf");
    }

    #[test]
    fn nested_tables_keep_order_and_quote_keys() {
        let text = "[b]\nz = 1\na = [1.5, 2.5]\nt = { y = 2e-7, x = 'q' }\n[b.\"c.d\"]\ne = { f = 1 }\n[a]\n";
        let table: Table = text.parse().unwrap();
        let out = to_toml(&table).unwrap();
        // `table` serialises sorted: only the values are checked here
        let back: Table = out.parse().unwrap();
        assert_eq!(back, table);
        assert!(out.contains("t = { x = \"q\", y = 2e-7 }"), "{out}");
        assert!(out.contains("[b.\"c.d\"]\ne = { f = 1 }"), "{out}");
    }
}
