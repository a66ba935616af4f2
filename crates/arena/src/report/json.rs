//! `summary.json` and `--json`: one object, method → metric → value (NaN → null).

use crate::method::Method;
use serde_json::{Map, Value};
use std::collections::BTreeMap;

fn num(v: f64) -> Value {
    serde_json::Number::from_f64(v).map_or(Value::Null, Value::Number)
}

/// The JSON object: method → metric → value.
pub fn summary_json(aggs: &BTreeMap<Method, BTreeMap<String, f64>>) -> Value {
    let mut o = Map::new();
    for (m, a) in aggs {
        let mut mm = Map::new();
        for (k, v) in a {
            mm.insert(k.clone(), num(*v));
        }
        o.insert(m.name().into(), Value::Object(mm));
    }
    Value::Object(o)
}
