//! [`map_picture`]: a top view of the agent's online map (the explored grid, the surfaces
//! coloured by the map's goal similarity, the goal cells, the path driven).

use image::RgbImage;

use crate::viz::{fill_cell, heat_fraction, heat_rgb, square};

use super::{AgentError, CellState, MappingAgent};

/// Pixels per grid cell.
const SCALE: u32 = 2;
/// Colours: unknown, free, the path, the goal cells.
const UNKNOWN: [u8; 3] = [40, 40, 40];
const FREE: [u8; 3] = [225, 225, 225];
const PATH: [u8; 3] = [20, 60, 230];
const GOAL: [u8; 3] = [230, 0, 200];

/// A top view (north up, 2 pixels per cell) of the agent's map now: unknown cells dark, free
/// cells light, each surface cell coloured by the map's goal similarity (blue low, red high,
/// normalised over the surfaces seen), the cells the map classifies as the goal magenta, the
/// reported positions so far blue. `None` before the first frame.
///
/// # Errors
/// Map query errors.
pub fn map_picture(agent: &MappingAgent) -> Result<Option<RgbImage>, AgentError> {
    let Some(explored) = agent.mapper().explored() else {
        return Ok(None);
    };
    let states = explored.window(4);
    let (w, h) = (states.width as u32, states.height as u32);
    let mut img = RgbImage::new(w * SCALE, h * SCALE);
    for (i, s) in states.data.iter().enumerate() {
        let (x, y) = states.cell_of_index(i);
        let rgb = if *s == CellState::Unknown {
            UNKNOWN
        } else {
            FREE
        };
        fill_cell(&mut img, (x as u32, y as u32), h, SCALE, rgb);
    }
    let surface = explored.surface_points();
    let sims = agent
        .mapper()
        .goal_similarity(&surface, agent.goal_objects())?;
    let (lo, hi) = crate::viz::finite_min_max(&sims);
    for (p, s) in surface.iter().zip(&sims) {
        if let Some((x, y)) = states.cell_at(p.truncate()) {
            let t = heat_fraction(*s, lo, hi);
            fill_cell(&mut img, (x as u32, y as u32), h, SCALE, heat_rgb(t));
        }
    }
    let pixel = |p: crate::math::Vec2| {
        states.cell_at(p).map(|(x, y)| {
            (
                i64::from(x as u32 * SCALE),
                i64::from((h - 1 - y as u32) * SCALE),
            )
        })
    };
    for g in agent.goal_points() {
        if let Some((x, y)) = pixel(*g) {
            square(&mut img, x, y, 1, GOAL);
        }
    }
    for s in agent.trace() {
        if let Some((x, y)) = pixel(crate::math::Vec2::new(s.pose[0], s.pose[1])) {
            square(&mut img, x, y, 1, PATH);
        }
    }
    Ok(Some(img))
}
