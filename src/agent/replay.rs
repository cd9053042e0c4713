//! [`FrameReplay`]: the bounded set of frames an online map trains on.

use crate::map::{ObjectInfo, PreparedFrame, TrainingData};
use crate::sensor::NoiseConfig;

/// Frames kept for training, at most `capacity`; a [`TrainingData`].
///
/// When full, the frame most redundant with another leaves: the one whose camera is nearest
/// another frame's camera (distance in metres plus the heading difference at 1 m per radian,
/// ties to the older). Deterministic: it depends only on the frames.
#[derive(Clone, Debug)]
pub struct FrameReplay {
    capacity: usize,
    frames: Vec<PreparedFrame>,
    /// Per frame: the camera heading, radians.
    headings: Vec<f32>,
    objects: Vec<ObjectInfo>,
    noise: Option<NoiseConfig>,
    source: String,
}

impl FrameReplay {
    /// An empty replay of `capacity` frames (at least 2) for the given objects.
    pub fn new(
        capacity: usize,
        objects: Vec<ObjectInfo>,
        noise: Option<NoiseConfig>,
        source: impl Into<String>,
    ) -> Self {
        Self {
            capacity: capacity.max(2),
            frames: Vec::new(),
            headings: Vec::new(),
            objects,
            noise,
            source: source.into(),
        }
    }

    /// Adds a frame seen with camera heading `heading_rad`, evicting one when full.
    pub fn push(&mut self, frame: PreparedFrame, heading_rad: f32) {
        if self.frames.len() == self.capacity {
            let i = self.most_redundant();
            self.frames.remove(i);
            self.headings.remove(i);
        }
        self.frames.push(frame);
        self.headings.push(heading_rad);
    }

    /// Index of the frame nearest another frame.
    fn most_redundant(&self) -> usize {
        let n = self.frames.len();
        let mut best = (f32::INFINITY, 0);
        for i in 0..n {
            let mut nearest = f32::INFINITY;
            for j in 0..n {
                if i == j {
                    continue;
                }
                let d = self.frames[i].origin.distance(self.frames[j].origin)
                    + crate::physics::wrap_angle(self.headings[i] - self.headings[j]).abs();
                nearest = nearest.min(d);
            }
            if nearest < best.0 {
                best = (nearest, i);
            }
        }
        best.1
    }

    /// Frames held.
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    /// Whether no frame is held.
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }
}

impl TrainingData for FrameReplay {
    fn frame_count(&self) -> usize {
        self.frames.len()
    }
    fn frame(&self, i: usize) -> &PreparedFrame {
        &self.frames[i]
    }
    fn objects(&self) -> &[ObjectInfo] {
        &self.objects
    }
    fn noise(&self) -> Option<&NoiseConfig> {
        self.noise.as_ref()
    }
    fn source(&self) -> &str {
        &self.source
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Vec3;

    fn frame(x: f32) -> PreparedFrame {
        PreparedFrame {
            origin: Vec3::new(x, 0.0, 1.3),
            points: vec![Vec3::new(x + 1.0, 0.0, 0.5)],
            instance_ids: vec![1],
        }
    }

    #[test]
    fn a_full_replay_drops_the_most_redundant_frame() {
        let mut r = FrameReplay::new(3, Vec::new(), None, "test");
        for x in [0.0, 5.0, 5.1, 9.0] {
            r.push(frame(x), 0.0);
        }
        let xs: Vec<f32> = (0..r.len()).map(|i| r.frame(i).origin.x).collect();
        assert_eq!(xs, vec![0.0, 5.1, 9.0]);
    }
}
