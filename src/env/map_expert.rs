//! The map-based expert: a USA-Net map of the env's scene ([`crate::map::Trainer`] on a
//! simulated scan), trained once per (scene content, capture config, map config, encoder) and
//! cached on disk under `~/.cache/usanet/maps/<key>/`.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::Result;
use crate::embed::{Embedder, EncoderConfig};
use crate::map::{CHECKPOINT_META, InMemoryData, MapConfig, TrainedMap, Trainer};
use crate::scene::Scene;
use crate::sensor::{CaptureConfig, NoiseConfig};

use super::error::EnvError;

/// The planner the expert follows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ExpertSource {
    /// A grid over the exact scene field (an oracle).
    GroundTruth,
    /// A grid over the USA-Net map of the scene (trained on the expert's first use from a
    /// simulated scan, cached) [default: what a robot has].
    #[default]
    Map,
}

/// The expert: its source and, for `map`, how the map is captured and trained. Defaults in
/// brackets.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ExpertSpec {
    /// `map` or `ground_truth` (the oracle) [map].
    pub source: ExpertSource,
    /// The map's training config [`MapConfig::default`] (3000 steps).
    pub map: MapConfig,
    /// Downward frames of the simulated scan the map is trained on (look-up frames come on
    /// top, see `capture_look_up_every`) [240, as `usanet train` and the demo].
    pub capture_frames: usize,
    /// Scan image width, pixels [160].
    pub capture_width: u32,
    /// Scan image height, pixels [120].
    pub capture_height: u32,
    /// Noise preset of the scan (`none`, `realsense`, `realsense_bad_pose`) [realsense].
    pub capture_noise: String,
    /// Camera pitch of the scan, degrees [-20].
    pub capture_pitch_deg: f32,
    /// Every this many poses the scan also looks up (ceiling, tops of walls; 0 = never)
    /// [3, as [`CaptureConfig::look_up_every`]].
    pub capture_look_up_every: usize,
    /// Cache folder [`$XDG_CACHE_HOME/usanet/maps` or `~/.cache/usanet/maps`].
    pub cache_dir: Option<PathBuf>,
    /// A map folder of this scene written by `usanet train` (or the demo) to plan on instead
    /// of training one; relative to the spec file's directory. The capture and map fields
    /// above are then unused [none].
    pub map_dir: Option<PathBuf>,
}

impl Default for ExpertSpec {
    fn default() -> Self {
        Self {
            source: ExpertSource::Map,
            map: MapConfig::default(),
            capture_frames: 240,
            capture_width: 160,
            capture_height: 120,
            capture_noise: "realsense".into(),
            capture_pitch_deg: -20.0,
            capture_look_up_every: 3,
            cache_dir: None,
            map_dir: None,
        }
    }
}

impl ExpertSpec {
    /// The scan the map is trained on.
    ///
    /// # Errors
    /// [`EnvError`] for an unknown noise preset.
    pub fn capture_config(&self) -> Result<CaptureConfig> {
        Ok(CaptureConfig {
            frames: self.capture_frames,
            width: self.capture_width,
            height: self.capture_height,
            pitch_deg: self.capture_pitch_deg,
            look_up_every: self.capture_look_up_every,
            noise: NoiseConfig::preset(&self.capture_noise)?,
            ..CaptureConfig::default()
        })
    }
}

/// Where a map came from.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct MapCacheEntry {
    /// The cache key (hex).
    pub key: String,
    /// The map's folder (a [`Trainer::save`] checkpoint).
    pub dir: PathBuf,
    /// Whether the entry was already there (no training happened).
    pub reused: bool,
}

/// 64-bit FNV-1a, fed incrementally.
struct Fnv(u64);

impl Fnv {
    fn new() -> Self {
        Self(0xcbf2_9ce4_8422_2325)
    }
    fn bytes(&mut self, b: &[u8]) {
        for &x in b {
            self.0 ^= u64::from(x);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    fn f32s(&mut self, v: impl IntoIterator<Item = f32>) {
        for x in v {
            self.bytes(&x.to_bits().to_le_bytes());
        }
    }
    fn str(&mut self, s: &str) {
        self.bytes(&(s.len() as u64).to_le_bytes());
        self.bytes(s.as_bytes());
    }
}

/// A hash of what a map learns from: every object's name, label, description, instance id,
/// vertex positions and triangles.
pub fn scene_content_hash(scene: &Scene) -> u64 {
    let mut h = Fnv::new();
    for o in &scene.objects {
        h.str(&o.name);
        h.str(&o.label);
        h.str(o.description.as_deref().unwrap_or(""));
        h.bytes(&o.instance_id.to_le_bytes());
        for m in &o.meshes {
            h.bytes(&(m.positions.len() as u64).to_le_bytes());
            h.f32s(m.positions.iter().flat_map(|p| p.to_array()));
            for t in &m.triangles {
                for i in t {
                    h.bytes(&i.to_le_bytes());
                }
            }
        }
    }
    h.0
}

/// The cache key of the map of `scene` under `spec` and `encoder`: 16 hex digits over the
/// scene content hash and the JSON of the capture and map configs and the encoder.
pub fn map_cache_key(scene: &Scene, spec: &ExpertSpec, encoder: &EncoderConfig) -> String {
    let mut h = Fnv::new();
    h.bytes(&scene_content_hash(scene).to_le_bytes());
    let capture = spec.capture_config().ok();
    for part in [
        serde_json::to_string(&capture).unwrap_or_default(),
        serde_json::to_string(&spec.map).unwrap_or_default(),
        serde_json::to_string(encoder).unwrap_or_default(),
    ] {
        h.str(&part);
    }
    format!("{:016x}", h.0)
}

/// The default cache folder: `$XDG_CACHE_HOME/usanet/maps` or `$HOME/.cache/usanet/maps`.
///
/// # Errors
/// [`EnvError::MapCache`] when neither variable is set.
pub fn default_map_cache_dir() -> Result<PathBuf, EnvError> {
    let root = crate::store::cache_root().ok_or_else(|| EnvError::MapCache {
        path: PathBuf::from("~/.cache/usanet/maps"),
        message: "neither XDG_CACHE_HOME nor HOME is set: set `expert.cache_dir`".into(),
    })?;
    Ok(root.join("maps"))
}

/// The map of `scene` for `spec`: the spec's `map_dir` when it names one (its key is
/// `"map_dir"`), else loaded from the cache when its entry exists, else captured (a simulated
/// scan with the spec's noise), trained (`spec.map.steps` steps, a progress bar on a terminal)
/// and saved atomically into the cache.
///
/// # Errors
/// Capture, training, save and load errors; [`EnvError::MapCache`].
pub fn cached_map(
    scene: &Arc<Scene>,
    spec: &ExpertSpec,
    encoder_config: &EncoderConfig,
    encoder: Arc<dyn Embedder>,
) -> Result<(TrainedMap, MapCacheEntry)> {
    if let Some(dir) = &spec.map_dir {
        let map = TrainedMap::load(dir, Box::new(encoder))?;
        let entry = MapCacheEntry {
            key: "map_dir".into(),
            dir: dir.clone(),
            reused: true,
        };
        return Ok((map, entry));
    }
    let key = map_cache_key(scene, spec, encoder_config);
    let root = match &spec.cache_dir {
        Some(d) => d.clone(),
        None => default_map_cache_dir()?,
    };
    let dir = root.join(&key);
    let reused = dir.join(CHECKPOINT_META).is_file();
    if !reused {
        let data = InMemoryData::capture(
            scene.clone(),
            format!("env expert scan {key}"),
            &spec.capture_config()?,
            &crate::progress::Silent,
        )?;
        let mut trainer = Trainer::new(spec.map.clone(), &data, encoder.as_ref())?;
        // Minutes of work on an env's first use: plain lines on a terminal (no bar: the
        // library draws none).
        let progress: &dyn crate::progress::Progress = if std::io::stderr().is_terminal() {
            &crate::progress::LogLines::default()
        } else {
            &crate::progress::Silent
        };
        trainer.train(&data, spec.map.steps as u64, progress, None)?;
        trainer.save(&dir)?;
    }
    let map = TrainedMap::load(&dir, Box::new(encoder))?;
    Ok((map, MapCacheEntry { key, dir, reused }))
}
