//! [`ArtefactKey`]: a versioned sha256 naming one stored artefact, and [`KeyHasher`], which
//! builds one from raw content (a scene's meshes: see `Scene::content_key`).
//!
//! Keys chain: an artefact made from another one with some config gets
//! `parent.derive(stage, &config)`, a hash of the parent's key, the stage's name and the
//! config's JSON (fields in declaration order, floats printed exactly). So a capture's key
//! follows its scene and capture config, and a map's key follows its capture, map config and
//! encoder.

use std::fmt;

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

/// Bump when the meaning of a stored artefact changes without a config change (a new capture
/// or training algorithm), so that old entries are not reused.
pub const STORE_FORMAT_VERSION: u32 = 5;

/// A hex sha256 naming one stored artefact.
#[derive(Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct ArtefactKey(String);

/// Feeds raw content into a new [`ArtefactKey`]; every `put` is length-prefixed, so
/// `put(a); put(b)` and `put(a ++ b)` differ.
#[derive(Debug)]
pub struct KeyHasher(Sha256);

impl KeyHasher {
    /// A hasher for content of kind `domain` (e.g. `"scene"`); keys of different domains
    /// never collide.
    pub fn new(domain: &str) -> Self {
        let mut h = Self(Sha256::new());
        h.put(b"usanet-artefact");
        h.0.update(STORE_FORMAT_VERSION.to_le_bytes());
        h.put(domain.as_bytes());
        h
    }

    /// Adds `bytes`, length-prefixed.
    pub fn put(&mut self, bytes: &[u8]) {
        self.0.update((bytes.len() as u64).to_le_bytes());
        self.0.update(bytes);
    }

    /// Adds a text, length-prefixed.
    pub fn put_str(&mut self, text: &str) {
        self.put(text.as_bytes());
    }

    /// Adds an optional text; `None` differs from every text, the empty one included.
    pub fn put_opt_str(&mut self, text: Option<&str>) {
        match text {
            Some(t) => self.put(t.as_bytes()),
            None => self.marker(),
        }
    }

    /// Adds a number (a count, an id).
    pub fn put_u64(&mut self, value: u64) {
        self.0.update(value.to_le_bytes());
    }

    /// Adds floats by their bits, as one length-prefixed block.
    pub fn put_f32s(&mut self, values: impl Iterator<Item = f32>) {
        let mut buf = Vec::new();
        for v in values {
            buf.extend_from_slice(&v.to_bits().to_le_bytes());
        }
        self.put(&buf);
    }

    /// Adds a marker for an absent part (no length prefix can produce it).
    pub fn marker(&mut self) {
        self.0.update([0xff]);
    }

    /// The key.
    pub fn finish(self) -> ArtefactKey {
        ArtefactKey(hex(&self.0.finalize()))
    }
}

impl ArtefactKey {
    /// The key of an artefact made by `stage` from this key's artefact with `config`.
    ///
    /// # Errors
    /// The JSON error when `config` cannot be serialised (a non-finite float in a map key,
    /// say).
    pub fn derive(&self, stage: &str, config: &impl Serialize) -> Result<Self, serde_json::Error> {
        let json = serde_json::to_string(config)?;
        let mut h = KeyHasher::new("derived");
        h.put(self.0.as_bytes());
        h.put(stage.as_bytes());
        h.put(json.as_bytes());
        Ok(h.finish())
    }

    /// The full hex digest.
    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// The first 16 hex digits: the artefact's folder name.
    pub fn short(&self) -> &str {
        &self.0[..16]
    }
}

impl fmt::Display for ArtefactKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.short())
    }
}

/// Lower-case hex of `bytes`.
pub fn hex(bytes: &[u8]) -> String {
    use fmt::Write;
    let mut s = String::with_capacity(bytes.len() * 2);
    for b in bytes {
        let _ = write!(s, "{b:02x}");
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sha256_of_known_bytes() {
        // Guards the hex encoding against a reordering bug: sha256("abc").
        let d = Sha256::digest(b"abc");
        assert_eq!(
            hex(&d),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
    }

    fn key(parts: &[&[u8]]) -> ArtefactKey {
        let mut h = KeyHasher::new("test");
        for p in parts {
            h.put(p);
        }
        h.finish()
    }

    #[test]
    fn puts_are_length_prefixed_and_domains_apart() {
        assert_eq!(key(&[b"ab", b"c"]), key(&[b"ab", b"c"]));
        assert_ne!(key(&[b"ab", b"c"]), key(&[b"a", b"bc"]));
        assert_ne!(key(&[b"abc"]), key(&[b"ab", b"c"]));
        let mut other = KeyHasher::new("other");
        other.put(b"abc");
        assert_ne!(other.finish(), key(&[b"abc"]));
        let (mut none, mut empty) = (KeyHasher::new("t"), KeyHasher::new("t"));
        none.put_opt_str(None);
        empty.put_opt_str(Some(""));
        assert_ne!(none.finish(), empty.finish());
    }

    #[test]
    fn derived_keys_follow_stage_and_config() {
        let base = key(&[b"scene"]);
        let k = base.derive("capture", &(1, "a")).unwrap();
        assert_eq!(k, base.derive("capture", &(1, "a")).unwrap());
        assert_ne!(k, base.derive("map", &(1, "a")).unwrap());
        assert_ne!(k, base.derive("capture", &(2, "a")).unwrap());
        assert_ne!(k, key(&[b"other"]).derive("capture", &(1, "a")).unwrap());
        assert_eq!(k.short().len(), 16);
        assert_eq!(k.as_str().len(), 64);
        assert!(k.as_str().starts_with(k.short()));
        let bad = std::collections::HashMap::from([(vec![1u8], 1)]);
        assert!(base.derive("x", &bad).is_err(), "a non-string map key");
    }
}
