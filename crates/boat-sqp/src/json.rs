//! Strict JSON reading for every file format of the crate (scenarios,
//! results, settings, Monte Carlo campaigns).
//!
//! serde's derived structs accept a JSON array in place of an object (the
//! fields in declaration order), so `"limits": [10000, 1.2, 500]` would set
//! whichever field comes third. [`parse_strict`] refuses that, names the
//! path of every other bad value (serde_path_to_error), and refuses text
//! after the value, as `serde_json::from_str` does.

use serde::de::DeserializeOwned;
use serde::Serialize;
use serde_json::Value;

/// A parse failure: the path of the bad value (`horizon.dt`,
/// `obstacles[2]`; empty at the top level) and the message.
#[derive(Debug, Clone, PartialEq)]
pub struct ParseFailure {
    /// Path of the bad value, empty when it is the whole text.
    pub path: String,
    /// What is wrong (serde_json's message, with its position).
    pub message: String,
}

/// Parse JSON text into `T`: unknown keys are errors where `T` says so,
/// nothing but whitespace may follow the value, and an object of `T` given
/// as an array is an error naming its path.
pub fn parse_strict<T: DeserializeOwned + Serialize>(text: &str) -> Result<T, ParseFailure> {
    let mut de = serde_json::Deserializer::from_str(text);
    let parsed: T = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let path = e.path().to_string();
        failure(path, e.into_inner().to_string())
    })?;
    de.end()
        .map_err(|e| failure(String::new(), e.to_string()))?;
    let input: Value =
        serde_json::from_str(text).map_err(|e| failure(String::new(), e.to_string()))?;
    let canonical =
        serde_json::to_value(&parsed).map_err(|e| failure(String::new(), e.to_string()))?;
    let mut path = String::new();
    if array_for_object(&input, &canonical, &mut path) {
        return Err(failure(
            path,
            "expected an object with named fields, not an array".into(),
        ));
    }
    Ok(parsed)
}

/// serde_path_to_error writes "." for the top level and "?" where the text
/// ended before a key was read: neither names a field. serde_json's word for an array longer than its fixed length inside the
/// text is "trailing characters": said plainly where a path names it.
fn failure(path: String, message: String) -> ParseFailure {
    let path = if path == "." || path == "?" {
        String::new()
    } else {
        path
    };
    let message = if !path.is_empty() && message.starts_with("trailing characters") {
        format!("more elements than expected ({message})")
    } else {
        message
    };
    ParseFailure { path, message }
}

/// Whether `input` holds an array where `canonical` (the parsed value
/// written back) holds an object; `path` is left at the first such place.
fn array_for_object(input: &Value, canonical: &Value, path: &mut String) -> bool {
    match (input, canonical) {
        (Value::Array(_), Value::Object(_)) => true,
        (Value::Object(a), Value::Object(b)) => a.iter().any(|(key, v)| {
            b.get(key)
                .is_some_and(|w| descend(path, &format!(".{key}"), |p| array_for_object(v, w, p)))
        }),
        (Value::Array(a), Value::Array(b)) => a
            .iter()
            .zip(b)
            .enumerate()
            .any(|(i, (v, w))| descend(path, &format!("[{i}]"), |p| array_for_object(v, w, p))),
        _ => false,
    }
}

/// Run `f` with `segment` appended to `path`; keep it there when `f` finds.
fn descend(path: &mut String, segment: &str, f: impl FnOnce(&mut String) -> bool) -> bool {
    let len = path.len();
    path.push_str(
        segment
            .strip_prefix('.')
            .filter(|_| len == 0)
            .unwrap_or(segment),
    );
    let found = f(path);
    if !found {
        path.truncate(len);
    }
    found
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[derive(Debug, Serialize, Deserialize, PartialEq, Default)]
    #[serde(deny_unknown_fields, default)]
    struct Inner {
        a: f64,
        b: f64,
    }

    #[derive(Debug, Serialize, Deserialize, PartialEq, Default)]
    #[serde(deny_unknown_fields, default)]
    struct Outer {
        inner: Inner,
        list: Vec<Inner>,
        pair: [f64; 2],
    }

    #[test]
    fn objects_and_fixed_arrays_parse() {
        let o: Outer = parse_strict(r#"{"inner": {"a": 1}, "list": [{"b": 2}], "pair": [3, 4]}"#)
            .expect("valid");
        let want = Outer {
            inner: Inner { a: 1.0, b: 0.0 },
            list: vec![Inner { a: 0.0, b: 2.0 }],
            pair: [3.0, 4.0],
        };
        assert_eq!(o, want);
    }

    #[test]
    fn an_array_for_an_object_is_named() {
        let e = parse_strict::<Outer>(r#"{"inner": [1, 2]}"#).unwrap_err();
        assert_eq!(e.path, "inner");
        assert!(e.message.contains("not an array"), "{e:?}");
        let e = parse_strict::<Outer>(r#"{"list": [{"a": 1}, [1, 2]]}"#).unwrap_err();
        assert_eq!(e.path, "list[1]");
        let e = parse_strict::<Outer>(r#"[{"a": 1}, [], [1, 2]]"#).unwrap_err();
        assert_eq!(e.path, "");
    }

    #[test]
    fn other_errors_keep_their_path_and_trailing_text_is_refused() {
        let e = parse_strict::<Outer>(r#"{"inner": {"a": "x"}}"#).unwrap_err();
        assert_eq!(e.path, "inner.a");
        let e = parse_strict::<Outer>(r#"{} {}"#).unwrap_err();
        assert_eq!(e.path, "");
        assert!(e.message.starts_with("trailing characters"), "{e:?}");
    }
}
