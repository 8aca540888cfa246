//! A JSON value that keeps its keys in order, so that `stmc merge` can read a
//! report, change a few values and write it back as the same bytes
//! `serde_json::to_string_pretty` gives for the report itself (serde_json's own
//! `Value` sorts keys; numbers round-trip exactly through its `Number`).

use std::fmt;

use serde::de::{self, Deserialize, Deserializer, MapAccess, SeqAccess, Visitor};
use serde::ser::{Serialize, SerializeMap, SerializeSeq, Serializer};

#[derive(Clone, Debug, PartialEq)]
pub enum Json {
    Null,
    Bool(bool),
    Num(serde_json::Number),
    Str(String),
    Arr(Vec<Json>),
    Obj(Vec<(String, Json)>),
}

impl Json {
    pub fn get(&self, key: &str) -> Option<&Json> {
        match self {
            Json::Obj(kv) => kv.iter().find(|(k, _)| k == key).map(|(_, v)| v),
            _ => None,
        }
    }

    pub fn get_mut(&mut self, key: &str) -> Option<&mut Json> {
        match self {
            Json::Obj(kv) => kv.iter_mut().find(|(k, _)| k == key).map(|(_, v)| v),
            _ => None,
        }
    }

    /// Set `key` (in place if present, else after `after` if present, else at the end).
    pub fn set(&mut self, key: &str, value: Json, after: Option<&str>) {
        let Json::Obj(kv) = self else { return };
        if let Some(slot) = kv.iter_mut().find(|(k, _)| k == key) {
            slot.1 = value;
            return;
        }
        let at = after
            .and_then(|a| kv.iter().position(|(k, _)| k == a))
            .map_or(kv.len(), |i| i + 1);
        kv.insert(at, (key.to_string(), value));
    }

    pub fn remove(&mut self, key: &str) -> Option<Json> {
        let Json::Obj(kv) = self else { return None };
        let i = kv.iter().position(|(k, _)| k == key)?;
        Some(kv.remove(i).1)
    }

    pub fn as_u64(&self) -> Option<u64> {
        match self {
            Json::Num(n) => n.as_u64(),
            _ => None,
        }
    }

    pub fn as_str(&self) -> Option<&str> {
        match self {
            Json::Str(s) => Some(s),
            _ => None,
        }
    }

    /// Any serialisable value, through its JSON text (keeps its field order).
    pub fn of<T: Serialize>(v: &T) -> Json {
        let text = serde_json::to_string(v).expect("serialises");
        serde_json::from_str(&text).expect("own output parses")
    }

    pub fn pretty(&self) -> String {
        serde_json::to_string_pretty(self).expect("serialises") + "\n"
    }
}

impl Serialize for Json {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Json::Null => s.serialize_unit(),
            Json::Bool(b) => s.serialize_bool(*b),
            Json::Num(n) => n.serialize(s),
            Json::Str(t) => s.serialize_str(t),
            Json::Arr(a) => {
                let mut seq = s.serialize_seq(Some(a.len()))?;
                for v in a {
                    seq.serialize_element(v)?;
                }
                seq.end()
            }
            Json::Obj(kv) => {
                let mut map = s.serialize_map(Some(kv.len()))?;
                for (k, v) in kv {
                    map.serialize_entry(k, v)?;
                }
                map.end()
            }
        }
    }
}

struct JsonVisitor;

impl<'de> Visitor<'de> for JsonVisitor {
    type Value = Json;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a JSON value")
    }
    fn visit_unit<E: de::Error>(self) -> Result<Json, E> {
        Ok(Json::Null)
    }
    fn visit_none<E: de::Error>(self) -> Result<Json, E> {
        Ok(Json::Null)
    }
    fn visit_bool<E: de::Error>(self, b: bool) -> Result<Json, E> {
        Ok(Json::Bool(b))
    }
    fn visit_u64<E: de::Error>(self, n: u64) -> Result<Json, E> {
        Ok(Json::Num(n.into()))
    }
    fn visit_i64<E: de::Error>(self, n: i64) -> Result<Json, E> {
        Ok(Json::Num(n.into()))
    }
    fn visit_f64<E: de::Error>(self, x: f64) -> Result<Json, E> {
        Ok(serde_json::Number::from_f64(x).map_or(Json::Null, Json::Num))
    }
    fn visit_str<E: de::Error>(self, s: &str) -> Result<Json, E> {
        Ok(Json::Str(s.to_string()))
    }
    fn visit_string<E: de::Error>(self, s: String) -> Result<Json, E> {
        Ok(Json::Str(s))
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut a: A) -> Result<Json, A::Error> {
        let mut out = Vec::new();
        while let Some(v) = a.next_element()? {
            out.push(v);
        }
        Ok(Json::Arr(out))
    }
    fn visit_map<A: MapAccess<'de>>(self, mut a: A) -> Result<Json, A::Error> {
        let mut out = Vec::new();
        while let Some((k, v)) = a.next_entry::<String, Json>()? {
            out.push((k, v));
        }
        Ok(Json::Obj(out))
    }
}

impl<'de> Deserialize<'de> for Json {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Json, D::Error> {
        d.deserialize_any(JsonVisitor)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_pretty_output_byte_for_byte() {
        #[derive(serde::Serialize)]
        struct R {
            zeta: f64,
            alpha: Vec<f64>,
            n: u64,
            none: Option<f64>,
            neg: f64,
            s: &'static str,
        }
        let r = R {
            zeta: 0.1 + 0.2,
            alpha: vec![
                1.0,
                -0.0,
                1e-300,
                123456789.12345679,
                0.1f64.sqrt(),
                f64::NAN,
            ],
            n: 40,
            none: None,
            neg: -500.0,
            s: "a \"quoted\" … text",
        };
        let text = serde_json::to_string_pretty(&r).unwrap() + "\n";
        let j: Json = serde_json::from_str(&text).unwrap();
        assert_eq!(j.pretty(), text);
        assert!(text.find("zeta").unwrap() < text.find("alpha").unwrap());
    }
}
