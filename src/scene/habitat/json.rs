//! Typed access to fields of Habitat JSON files, with errors that name file and field.

use std::path::Path;

use serde_json::Value;

use crate::math::{Quat, Vec3};

use super::super::error::SceneError;

/// Reads and parses a JSON file.
pub(crate) fn read_json(path: &Path) -> Result<Value, SceneError> {
    let text = std::fs::read_to_string(path).map_err(|e| SceneError::io(path, e))?;
    serde_json::from_str(&text).map_err(|e| SceneError::Json {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

/// A view of one JSON object with the file it came from, for typed field access.
pub(crate) struct Fields<'a> {
    pub(crate) path: &'a Path,
    pub(crate) prefix: String,
    pub(crate) value: &'a Value,
}

impl<'a> Fields<'a> {
    pub(crate) fn new(path: &'a Path, prefix: impl Into<String>, value: &'a Value) -> Self {
        Self {
            path,
            prefix: prefix.into(),
            value,
        }
    }

    fn name(&self, key: &str) -> String {
        if self.prefix.is_empty() {
            key.to_string()
        } else {
            format!("{}.{key}", self.prefix)
        }
    }

    fn err(&self, key: &str, message: impl Into<String>) -> SceneError {
        SceneError::field(self.path, self.name(key), message)
    }

    /// An optional string field.
    pub(crate) fn str(&self, key: &str) -> Result<Option<&'a str>, SceneError> {
        match self.value.get(key) {
            None | Some(Value::Null) => Ok(None),
            Some(Value::String(s)) => Ok(Some(s)),
            Some(other) => Err(self.err(key, format!("expected a string, found {other}"))),
        }
    }

    /// An optional finite number.
    pub(crate) fn f32(&self, key: &str) -> Result<Option<f32>, SceneError> {
        match self.value.get(key) {
            None | Some(Value::Null) => Ok(None),
            Some(v) => match v.as_f64() {
                Some(x) if x.is_finite() => Ok(Some(x as f32)),
                _ => Err(self.err(key, format!("expected a finite number, found {v}"))),
            },
        }
    }

    /// An optional integer.
    pub(crate) fn i64(&self, key: &str) -> Result<Option<i64>, SceneError> {
        match self.value.get(key) {
            None | Some(Value::Null) => Ok(None),
            Some(v) => v
                .as_i64()
                .map(Some)
                .ok_or_else(|| self.err(key, format!("expected an integer, found {v}"))),
        }
    }

    /// An optional array of `N` finite numbers.
    pub(crate) fn floats<const N: usize>(&self, key: &str) -> Result<Option<[f32; N]>, SceneError> {
        let Some(v) = self.value.get(key).filter(|v| !v.is_null()) else {
            return Ok(None);
        };
        let arr = v
            .as_array()
            .filter(|a| a.len() == N)
            .ok_or_else(|| self.err(key, format!("expected an array of {N} numbers, found {v}")))?;
        let mut out = [0.0f32; N];
        for (i, x) in arr.iter().enumerate() {
            out[i] =
                x.as_f64().filter(|x| x.is_finite()).ok_or_else(|| {
                    self.err(key, format!("element {i} is not a finite number: {x}"))
                })? as f32;
        }
        Ok(Some(out))
    }

    /// An optional 3-vector.
    pub(crate) fn vec3(&self, key: &str) -> Result<Option<Vec3>, SceneError> {
        Ok(self.floats::<3>(key)?.map(Vec3::from))
    }

    /// An optional quaternion written as **[w, x, y, z]** (Habitat's order), normalised.
    pub(crate) fn quat_wxyz(&self, key: &str) -> Result<Option<Quat>, SceneError> {
        let Some([w, x, y, z]) = self.floats::<4>(key)? else {
            return Ok(None);
        };
        let q = Quat::from_xyzw(x, y, z, w);
        let len = q.length();
        if len < 1e-6 {
            return Err(self.err(key, "quaternion [w,x,y,z] has zero length"));
        }
        Ok(Some(q / len))
    }

    /// An optional sub-object.
    pub(crate) fn object(&self, key: &str) -> Result<Option<Fields<'a>>, SceneError> {
        match self.value.get(key) {
            None | Some(Value::Null) => Ok(None),
            Some(v @ Value::Object(_)) => Ok(Some(Fields::new(self.path, self.name(key), v))),
            Some(other) => Err(self.err(key, format!("expected an object, found {other}"))),
        }
    }

    /// The elements of the array `items` at `key`, each read by `element` (from its index
    /// and value; `None`: it is not `expected`, an error naming the element).
    fn elements<T>(
        &self,
        key: &str,
        items: &'a [Value],
        expected: &str,
        element: impl Fn(usize, &'a Value) -> Option<T>,
    ) -> Result<Vec<T>, SceneError> {
        items
            .iter()
            .enumerate()
            .map(|(i, v)| {
                element(i, v).ok_or_else(|| {
                    self.err(key, format!("element {i}: expected {expected}, found {v}"))
                })
            })
            .collect()
    }

    /// An optional array of sub-objects.
    pub(crate) fn objects(&self, key: &str) -> Result<Vec<Fields<'a>>, SceneError> {
        match self.value.get(key) {
            None | Some(Value::Null) => Ok(Vec::new()),
            Some(Value::Array(items)) => self.elements(key, items, "an object", |i, v| {
                v.is_object()
                    .then(|| Fields::new(self.path, format!("{}[{i}]", self.name(key)), v))
            }),
            Some(other) => Err(self.err(key, format!("expected an array, found {other}"))),
        }
    }

    /// An optional array of strings.
    pub(crate) fn strings(&self, key: &str) -> Result<Vec<&'a str>, SceneError> {
        match self.value.get(key) {
            None | Some(Value::Null) => Ok(Vec::new()),
            Some(Value::Array(items)) => self.elements(key, items, "a string", |_, v| v.as_str()),
            Some(Value::String(s)) => Ok(vec![s.as_str()]),
            Some(other) => {
                Err(self.err(key, format!("expected an array of strings, found {other}")))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arrays_read_element_by_element_and_name_the_bad_element() {
        let value = serde_json::json!({
            "objs": [{"a": 1}, {"b": 2}],
            "mixed": [{"a": 1}, 3],
            "names": ["sofa", "bed"],
            "one": "sofa",
            "bad_names": ["sofa", 7],
        });
        let path = Path::new("scene.json");
        let f = Fields::new(path, "root", &value);
        let objs = f.objects("objs").unwrap();
        assert_eq!(objs.len(), 2);
        assert_eq!(objs[1].prefix, "root.objs[1]");
        assert!(objs[1].value.get("b").is_some());
        assert!(f.objects("absent").unwrap().is_empty());
        let err = f.objects("mixed").err().unwrap().to_string();
        assert!(
            err.contains("scene.json") && err.contains("root.mixed"),
            "{err}"
        );
        assert!(
            err.contains("element 1: expected an object, found 3"),
            "{err}"
        );
        assert_eq!(f.strings("names").unwrap(), ["sofa", "bed"]);
        assert_eq!(f.strings("one").unwrap(), ["sofa"]);
        let err = f.strings("bad_names").unwrap_err().to_string();
        assert!(
            err.contains("element 1: expected a string, found 7"),
            "{err}"
        );
        let err = f.strings("objs").unwrap_err().to_string();
        assert!(err.contains("element 0: expected a string"), "{err}");
    }
}
