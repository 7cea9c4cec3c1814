//! Source locations of scene keys: TOML text to a JSON tree, and key path to line/column.

use serde_json::{Map, Number, Value};
use toml_edit::{Document, Item, Table};

/// Converts a parsed TOML document into the JSON tree the scene schema is read from.
pub fn toml_to_json(table: &Table) -> Value {
    let mut map = Map::new();
    for (key, item) in table.iter() {
        if let Some(value) = item_to_json(item) {
            map.insert(key.to_string(), value);
        }
    }
    Value::Object(map)
}

fn item_to_json(item: &Item) -> Option<Value> {
    match item {
        Item::None => None,
        Item::Value(v) => Some(value_to_json(v)),
        Item::Table(t) => Some(toml_to_json(t)),
        Item::ArrayOfTables(a) => Some(Value::Array(a.iter().map(toml_to_json).collect())),
    }
}

/// Converts one TOML value to JSON (datetimes become strings).
pub fn value_to_json(value: &toml_edit::Value) -> Value {
    use toml_edit::Value as V;
    match value {
        V::String(s) => Value::String(s.value().clone()),
        V::Integer(i) => Value::Number(Number::from(*i.value())),
        V::Float(f) => {
            Number::from_f64(*f.value()).map(Value::Number).unwrap_or_else(|| Value::String(f.value().to_string()))
        }
        V::Boolean(b) => Value::Bool(*b.value()),
        V::Datetime(d) => Value::String(d.value().to_string()),
        V::Array(a) => Value::Array(a.iter().map(value_to_json).collect()),
        V::InlineTable(t) => {
            let mut map = Map::new();
            for (k, v) in t.iter() {
                map.insert(k.to_string(), value_to_json(v));
            }
            Value::Object(map)
        }
    }
}

/// 1-based line and column of a byte offset.
pub fn line_column(text: &str, offset: usize) -> (u32, u32) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() as u32 + 1;
    let column = before.rsplit('\n').next().map_or(0, |s| s.chars().count()) as u32 + 1;
    (line, column)
}

/// Byte offset of the deepest part of `path` (dot-separated, array indices as numbers)
/// that exists in the document: the key itself when present, else its nearest parent.
pub fn locate(doc: &Document<String>, path: &str) -> Option<usize> {
    let mut best: Option<usize> = None;
    let mut current = Node::Table(doc.as_table());
    for segment in path.split('.').filter(|s| !s.is_empty()) {
        let next = match current {
            Node::Table(t) => t.get_key_value(segment).map(|(k, item)| {
                if let Some(span) = k.span() {
                    best = Some(span.start);
                }
                node_of_item(item)
            }),
            Node::InlineTable(t) => t.get_key_value(segment).map(|(k, v)| {
                if let Some(span) = k.span() {
                    best = Some(span.start);
                }
                node_of_item(v)
            }),
            Node::Tables(a) => segment.parse::<usize>().ok().and_then(|i| a.get(i)).map(|t| {
                if let Some(span) = t.span() {
                    best = Some(span.start);
                }
                Node::Table(t)
            }),
            Node::Array(a) => segment.parse::<usize>().ok().and_then(|i| a.get(i)).map(|v| {
                if let Some(span) = v.span() {
                    best = Some(span.start);
                }
                node_of_value(v)
            }),
            Node::Leaf => None,
        };
        match next {
            Some(n) => current = n,
            None => break,
        }
    }
    best
}

enum Node<'a> {
    Table(&'a Table),
    InlineTable(&'a toml_edit::InlineTable),
    Tables(&'a toml_edit::ArrayOfTables),
    Array(&'a toml_edit::Array),
    Leaf,
}

fn node_of_item(item: &Item) -> Node<'_> {
    match item {
        Item::Table(t) => Node::Table(t),
        Item::ArrayOfTables(a) => Node::Tables(a),
        Item::Value(v) => node_of_value(v),
        Item::None => Node::Leaf,
    }
}

fn node_of_value(value: &toml_edit::Value) -> Node<'_> {
    match value {
        toml_edit::Value::InlineTable(t) => Node::InlineTable(t),
        toml_edit::Value::Array(a) => Node::Array(a),
        _ => Node::Leaf,
    }
}
