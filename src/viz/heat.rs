//! The heat colour map: blue (low) → green → red (high).

/// Blue (low) → green → red (high) for `t` in [0, 1] (clamped).
pub fn heat_rgb(t: f32) -> [u8; 3] {
    heat_rgb_dimmed(t, 1.0)
}

/// [`heat_rgb`] with every channel scaled by `dim` (1 = full brightness), e.g. to show cells
/// that are not free.
pub fn heat_rgb_dimmed(t: f32, dim: f32) -> [u8; 3] {
    let t = t.clamp(0.0, 1.0);
    [
        (255.0 * t * dim) as u8,
        (255.0 * (1.0 - (2.0 * t - 1.0).abs()) * dim) as u8,
        (255.0 * (1.0 - t) * dim) as u8,
    ]
}

/// Where `value` lies between `lo` and `hi`, clamped to [0, 1] (a range narrower than 1e-9
/// counts as 1e-9 wide).
pub fn heat_fraction(value: f32, lo: f32, hi: f32) -> f32 {
    ((value - lo) / (hi - lo).max(1e-9)).clamp(0.0, 1.0)
}

/// The minimum and maximum of the finite `values` (`(inf, -inf)` when none is finite).
pub fn finite_min_max<'a>(values: impl IntoIterator<Item = &'a f32>) -> (f32, f32) {
    values
        .into_iter()
        .filter(|v| v.is_finite())
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ends_and_middle_of_the_colour_map() {
        assert_eq!(heat_rgb(0.0), [0, 0, 255]);
        assert_eq!(heat_rgb(0.5), [127, 255, 127]);
        assert_eq!(heat_rgb(1.0), [255, 0, 0]);
        assert_eq!(heat_rgb(-3.0), heat_rgb(0.0));
        assert_eq!(heat_rgb(7.0), heat_rgb(1.0));
        assert_eq!(heat_rgb_dimmed(1.0, 0.45), [114, 0, 0]);
        for k in 0..=100 {
            let t = k as f32 / 100.0;
            assert_eq!(heat_rgb(t), heat_rgb_dimmed(t, 1.0));
        }
    }

    #[test]
    fn fraction_and_range() {
        assert_eq!(heat_fraction(2.0, 1.0, 3.0), 0.5);
        assert_eq!(heat_fraction(5.0, 1.0, 3.0), 1.0);
        assert_eq!(heat_fraction(1.0, 1.0, 1.0), 0.0);
        assert_eq!(finite_min_max(&[3.0, f32::NAN, -1.0, 2.0]), (-1.0, 3.0));
        assert_eq!(
            finite_min_max(&[f32::NAN]),
            (f32::INFINITY, f32::NEG_INFINITY)
        );
    }
}
