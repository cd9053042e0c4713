//! [`CachedEmbedder`]: memoises the vectors of texts seen before (labels are embedded many
//! times).

use std::collections::HashMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, PoisonError};

use super::{EmbedError, Embedder};

/// Default number of distinct texts a [`CachedEmbedder`] keeps.
pub const DEFAULT_CACHE_CAPACITY: usize = 65_536;

/// Hit and miss counts of a [`CachedEmbedder`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CacheStats {
    /// Texts answered from the cache.
    pub hits: u64,
    /// Texts that went to the wrapped encoder.
    pub misses: u64,
    /// Distinct texts stored now.
    pub entries: usize,
}

/// A thread-safe cache in front of any [`Embedder`].
///
/// Texts not yet cached are embedded **one at a time**, so a text's vector never depends on
/// which other texts happened to share its batch (padding can change the last float bits):
/// the cached vector of a text is the same whatever the order or the threads that asked for
/// it first. When `capacity` distinct texts are stored the cache is emptied and starts over
/// (cheap and deterministic; embeddings themselves do not change).
pub struct CachedEmbedder<E> {
    inner: E,
    capacity: usize,
    map: Mutex<HashMap<String, Arc<[f32]>>>,
    hits: AtomicU64,
    misses: AtomicU64,
}

impl<E: Embedder> CachedEmbedder<E> {
    /// Wraps `inner` with room for [`DEFAULT_CACHE_CAPACITY`] texts.
    pub fn new(inner: E) -> Self {
        Self::with_capacity(inner, DEFAULT_CACHE_CAPACITY)
    }

    /// Wraps `inner` with room for `capacity` texts (at least 1).
    pub fn with_capacity(inner: E, capacity: usize) -> Self {
        Self {
            inner,
            capacity: capacity.max(1),
            map: Mutex::new(HashMap::new()),
            hits: AtomicU64::new(0),
            misses: AtomicU64::new(0),
        }
    }

    /// The wrapped encoder.
    pub fn inner(&self) -> &E {
        &self.inner
    }

    /// Hit and miss counts so far.
    pub fn stats(&self) -> CacheStats {
        CacheStats {
            hits: self.hits.load(Ordering::Relaxed),
            misses: self.misses.load(Ordering::Relaxed),
            entries: self
                .map
                .lock()
                .unwrap_or_else(PoisonError::into_inner)
                .len(),
        }
    }

    fn lookup(&self, text: &str) -> Option<Arc<[f32]>> {
        self.map
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .get(text)
            .cloned()
    }

    fn store(&self, text: &str, vector: Arc<[f32]>) {
        let mut map = self.map.lock().unwrap_or_else(PoisonError::into_inner);
        if map.len() >= self.capacity && !map.contains_key(text) {
            map.clear();
        }
        map.insert(text.to_owned(), vector);
    }
}

impl<E: Embedder> Embedder for CachedEmbedder<E> {
    fn dim(&self) -> usize {
        self.inner.dim()
    }

    fn embed_batch(&self, texts: &[&str]) -> Result<Vec<Vec<f32>>, EmbedError> {
        let mut out = Vec::with_capacity(texts.len());
        for text in texts {
            let vector = match self.lookup(text) {
                Some(v) => {
                    self.hits.fetch_add(1, Ordering::Relaxed);
                    v
                }
                None => {
                    self.misses.fetch_add(1, Ordering::Relaxed);
                    // Computed outside the lock; two threads racing on one text compute the
                    // same vector, so either insert is fine.
                    let v: Arc<[f32]> = self.inner.embed(text)?.into();
                    self.store(text, v.clone());
                    v
                }
            };
            out.push(vector.to_vec());
        }
        Ok(out)
    }
}

impl<E: std::fmt::Debug> std::fmt::Debug for CachedEmbedder<E> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CachedEmbedder")
            .field("inner", &self.inner)
            .field("capacity", &self.capacity)
            .finish_non_exhaustive()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::embed::HashedConfig;

    /// Counts how often the wrapped encoder is really called.
    struct Counting {
        inner: crate::embed::Hashed,
        calls: AtomicU64,
    }

    impl Embedder for Counting {
        fn dim(&self) -> usize {
            self.inner.dim()
        }
        fn embed_batch(&self, texts: &[&str]) -> Result<Vec<Vec<f32>>, EmbedError> {
            self.calls.fetch_add(texts.len() as u64, Ordering::Relaxed);
            self.inner.embed_batch(texts)
        }
    }

    #[test]
    fn repeated_texts_hit_and_match_the_uncached_vectors() {
        let hashed = HashedConfig::default().init().unwrap();
        let cached = CachedEmbedder::with_capacity(
            Counting {
                inner: hashed.clone(),
                calls: AtomicU64::new(0),
            },
            3,
        );
        let texts = ["sofa", "chair", "sofa", "bed", "chair"];
        let got = cached.embed_batch(&texts).unwrap();
        assert_eq!(got, hashed.embed_batch(&texts).unwrap());
        assert_eq!(cached.inner().calls.load(Ordering::Relaxed), 3);
        let s = cached.stats();
        assert_eq!((s.hits, s.misses, s.entries), (2, 3, 3));
        // A fourth distinct text overflows capacity 3: the cache restarts, results unchanged.
        assert_eq!(
            cached.embed("table").unwrap(),
            hashed.embed("table").unwrap()
        );
        assert_eq!(cached.stats().entries, 1);
    }

    #[test]
    fn shared_between_threads() {
        let cached = Arc::new(CachedEmbedder::new(HashedConfig::default().init().unwrap()));
        let reference = HashedConfig::default()
            .init()
            .unwrap()
            .embed("couch")
            .unwrap();
        std::thread::scope(|s| {
            for _ in 0..4 {
                let c = cached.clone();
                let r = reference.clone();
                s.spawn(move || {
                    for _ in 0..50 {
                        assert_eq!(c.embed("couch").unwrap(), r);
                    }
                });
            }
        });
        assert_eq!(cached.stats().hits + cached.stats().misses, 200);
        assert_eq!(cached.stats().entries, 1);
    }
}
