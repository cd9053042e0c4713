//! Plans with a hallway: an open, shared end (living room, kitchen, dining room or open-plan
//! office, split by the binary space partition of [`super::layout`]) and, along the rest of
//! the plan's long side, a long narrow hallway with a row of rooms on one or both sides, each
//! opening onto it through its own door, the way houses, flats and office floors are laid out.
//!
//! Entry points: [`generate`] (through [`Layout::generate`] when the kinds hold a
//! [`RoomKind::Hallway`]), [`hallway_clear_width_m`].
//!
//! ```text
//!  +---------+------+-------+------+      y = Y
//!  |         | bed  | bath  | bed  |      north row
//!  | living  +--D---+---D---+--D---+      y = c1
//!  |         D         hallway     |      hallway, clear width 1.2-1.5 m
//!  +----D----+---D------+-----D----+      y = c0
//!  | kitchen | study    | bath     |      south row
//!  +---------+----------+----------+      y = 0
//!  x = 0     x = a (the open end)         x = X
//! ```
//!
//! The doors still form a tree (rooms - 1 of them): the open end's own, one from its room at
//! the hallway's end into the hallway, one from every room of the rows into the hallway.

use rand::Rng;

use crate::math::Vec2;

use super::layout::{
    DOOR_MARGIN_M, Door, Layout, Rect, Retry, Wall, assign_by_area, door_center, name_rooms,
    outer_walls, partition, split_doors,
};
use super::preset::{GeneratorConfig, RoomKind};

/// Range of the hallway's clear width (wall face to wall face) drawn, metres.
pub const HALLWAY_CLEAR_M: std::ops::Range<f32> = 1.2..1.5;

/// A hallway is at least this many times as long as it is wide (between wall centre lines).
pub const HALLWAY_MIN_ASPECT: f32 = 3.0;

/// Margin between the door at the hallway's end and the hallway's side walls (centre lines).
const END_DOOR_MARGIN_M: f32 = 0.05;

/// The clear width of a hallway of `rect` (between wall centre lines) with walls of
/// `thickness`: its short side less a wall.
pub fn hallway_clear_width_m(rect: &Rect, thickness: f32) -> f32 {
    rect.size().min_element() - thickness
}

/// Rounds to 0.1 m, the grid of every wall.
fn round(v: f32) -> f32 {
    (v * 10.0).round() / 10.0
}

/// A row of rooms along the hallway: the band `[y0, y1]` and its leaves.
struct Row {
    /// The band's lower and upper edges (wall centre lines).
    y0: f32,
    y1: f32,
    /// Whether the hallway lies above the band (its doors are in the band's upper wall).
    hallway_above: bool,
    /// Rooms in the row.
    rooms: usize,
}

/// One random plan of `size` with a hallway along X for `kinds` (one of them
/// [`RoomKind::Hallway`]): the public kinds ([`RoomKind::is_public`]) at the open end, the
/// others in rows along the hallway. The plan's X side should be the longer.
///
/// Fails (to be retried with new random draws) when the rooms do not fit with `min_room_m`
/// a side, fewer than two rooms would line the hallway, or no room of the open end shares a
/// door's width of wall with the hallway's end.
pub(crate) fn generate<R: Rng>(
    rng: &mut R,
    config: &GeneratorConfig,
    size: Vec2,
    kinds: &[RoomKind],
    min_room_m: f32,
) -> Result<Layout, Retry> {
    let mut public: Vec<RoomKind> = kinds.iter().copied().filter(|k| k.is_public()).collect();
    let mut private: Vec<RoomKind> = kinds
        .iter()
        .copied()
        .filter(|&k| !k.is_public() && k != RoomKind::Hallway)
        .collect();
    // Two shared rooms at the open end leave the living room its size; a third (the dining
    // room) opens onto the hallway.
    if public.len() > 2 {
        private.insert(0, public.remove(public.len() - 1));
    }
    if private.len() < 2 {
        return Err(Retry);
    }
    let t = config.wall_thickness_m;
    let hall_w = round(rng.random_range(HALLWAY_CLEAR_M) + t);
    let across = size.y - hall_w;
    // Rows on both sides (a double-loaded hallway) for three rooms or more, mostly.
    let p_double = if private.len() >= 3 { 0.85 } else { 0.25 };
    let double = across >= 2.0 * min_room_m && rng.random_bool(p_double);
    if across < min_room_m {
        return Err(Retry);
    }
    let c0 = if double {
        let c0 = round((0.5 + rng.random_range(-0.15..0.15f32)) * across);
        // max then min, not clamp: the bounds may cross by a rounding error.
        round(c0.max(min_room_m).min(across - min_room_m))
    } else if rng.random_bool(0.5) {
        // The hallway along the south wall, the rooms north of it.
        0.0
    } else {
        round(across)
    };
    let c1 = round(c0 + hall_w);
    let rows = if double {
        let odd = private.len() % 2 == 1;
        let south = private.len() / 2 + usize::from(odd && rng.random_bool(0.5));
        vec![
            Row {
                y0: 0.0,
                y1: c0,
                hallway_above: true,
                rooms: south,
            },
            Row {
                y0: c1,
                y1: size.y,
                hallway_above: false,
                rooms: private.len() - south,
            },
        ]
    } else {
        let (y0, y1, hallway_above) = if c0 == 0.0 {
            (c1, size.y, false)
        } else {
            (0.0, c0, true)
        };
        vec![Row {
            y0,
            y1,
            hallway_above,
            rooms: private.len(),
        }]
    };
    let per_row = rows.iter().map(|r| r.rooms).max().unwrap_or(0);
    // The open end: its share of the length after its rooms' share of the rooms. The hallway
    // is at least HALLWAY_MIN_ASPECT times as long as it is wide.
    let need_rows = (per_row as f32 * min_room_m).max(HALLWAY_MIN_ASPECT * hall_w);
    let need_open = if public.is_empty() {
        0.0
    } else {
        min_room_m.max(public.len() as f32 * min_room_m * min_room_m * 1.3 / size.y)
    };
    if need_rows + need_open > size.x {
        return Err(Retry);
    }
    let share = 1.2 * public.len() as f32 / (1.2 * public.len() as f32 + per_row as f32);
    let open_len = if public.is_empty() {
        0.0
    } else {
        round(size.x * (share + rng.random_range(-0.08..0.08f32)))
            .max(need_open)
            .min(size.x - need_rows)
    };
    let open_west = rng.random_bool(0.5);
    let (open_rect, x0, x1, end_x) = if open_west {
        (
            Rect::new(Vec2::ZERO, Vec2::new(open_len, size.y)),
            open_len,
            size.x,
            open_len,
        )
    } else {
        let a = round(size.x - open_len);
        (Rect::new(Vec2::new(a, 0.0), size), 0.0, a, a)
    };

    let mut leaves = Vec::new();
    let mut splits = Vec::new();
    if !public.is_empty() {
        partition(
            rng,
            open_rect,
            public.len(),
            min_room_m,
            &mut leaves,
            &mut splits,
        )?;
    }
    let open_leaves: Vec<usize> = (0..leaves.len()).collect();
    let mut walls = outer_walls(size);
    let mut doors = Vec::new();
    split_doors(rng, config, &leaves, &splits, &mut walls, &mut doors)?;

    let hallway = leaves.len();
    leaves.push(Rect::new(Vec2::new(x0, c0), Vec2::new(x1, c1)));
    if !public.is_empty() {
        // The wall between the open end and the rest, with the door into the hallway's end.
        walls.push(Wall {
            along_x: false,
            offset: end_x,
            from: 0.0,
            to: size.y,
        });
        let need = config.door_width_m + 2.0 * END_DOOR_MARGIN_M;
        let end = open_leaves.iter().find_map(|&i| {
            let r = leaves[i];
            let touches = if open_west {
                r.max.x == end_x
            } else {
                r.min.x == end_x
            };
            let (lo, hi) = (r.min.y.max(c0), r.max.y.min(c1));
            (touches && hi - lo >= need).then_some((i, lo, hi))
        });
        let Some((room, lo, hi)) = end else {
            return Err(Retry);
        };
        doors.push(Door {
            wall: walls.len() - 1,
            center: (0.5 * (lo + hi) * 100.0).round() / 100.0,
            width: config.door_width_m,
            rooms: [room, hallway],
        });
    }
    for (offset, present) in [(c0, c0 > 0.0), (c1, c1 < size.y)] {
        if present {
            walls.push(Wall {
                along_x: true,
                offset,
                from: x0,
                to: x1,
            });
        }
    }
    let hallway_walls: Vec<Option<usize>> = rows
        .iter()
        .map(|row| {
            let y = if row.hallway_above { c0 } else { c1 };
            walls.iter().rposition(|w| w.along_x && w.offset == y)
        })
        .collect();
    let min_width = min_room_m.max(config.door_width_m + 2.0 * DOOR_MARGIN_M);
    let mut row_leaves = Vec::new();
    for (row, wall) in rows.iter().zip(hallway_walls) {
        let Some(wall) = wall else {
            return Err(Retry);
        };
        let cuts = row_cuts(rng, x0, x1, row.rooms, min_width)?;
        for k in 0..row.rooms {
            let (a, b) = (cuts[k], cuts[k + 1]);
            let leaf = leaves.len();
            leaves.push(Rect::new(Vec2::new(a, row.y0), Vec2::new(b, row.y1)));
            row_leaves.push(leaf);
            if k > 0 {
                walls.push(Wall {
                    along_x: false,
                    offset: a,
                    from: row.y0,
                    to: row.y1,
                });
            }
            doors.push(Door {
                wall,
                center: door_center(rng, config, a, b),
                width: config.door_width_m,
                rooms: [leaf, hallway],
            });
        }
    }
    let mut assigned = vec![RoomKind::Hallway; leaves.len()];
    assign_by_area(&leaves, &open_leaves, &public, &mut assigned);
    assign_by_area(&leaves, &row_leaves, &private, &mut assigned);
    Ok(Layout {
        outer: Rect::new(Vec2::ZERO, size),
        rooms: name_rooms(&leaves, &assigned),
        walls,
        doors,
    })
}

/// The `n + 1` cut positions of `[x0, x1]` into `n` rooms of random widths (a fifth around
/// their even share), each at least `min_width_m` wide.
fn row_cuts<R: Rng>(
    rng: &mut R,
    x0: f32,
    x1: f32,
    n: usize,
    min_width_m: f32,
) -> Result<Vec<f32>, Retry> {
    let weights: Vec<f32> = (0..n).map(|_| rng.random_range(0.8..1.25f32)).collect();
    let total: f32 = weights.iter().sum();
    let mut cuts = vec![x0];
    let mut acc = 0.0;
    for w in &weights[..n.saturating_sub(1)] {
        acc += w;
        cuts.push(round(x0 + (x1 - x0) * acc / total));
    }
    cuts.push(x1);
    if cuts.windows(2).all(|c| c[1] - c[0] >= min_width_m - 1e-4) {
        Ok(cuts)
    } else {
        Err(Retry)
    }
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeSet;

    use super::super::placement::HALLWAY_PASSAGE_M;
    use super::super::{GeneratedScene, OccupancyGrid, Preset, generate};
    use super::*;
    use crate::scene::generate::MAX_ROOMS;

    fn scene(preset: Preset, seed: u64) -> GeneratedScene {
        generate(&GeneratorConfig::new(preset, seed)).unwrap()
    }

    fn hallways(l: &Layout) -> Vec<usize> {
        (0..l.rooms.len())
            .filter(|&i| l.rooms[i].kind == RoomKind::Hallway)
            .collect()
    }

    /// The rooms reached from room 0 through doors (breadth first over the door graph).
    fn through_doors(l: &Layout) -> BTreeSet<usize> {
        let mut seen = BTreeSet::from([0]);
        let mut queue = vec![0];
        while let Some(r) = queue.pop() {
            for d in l.doors.iter().filter(|d| d.rooms.contains(&r)) {
                let other = if d.rooms[0] == r {
                    d.rooms[1]
                } else {
                    d.rooms[0]
                };
                if seen.insert(other) {
                    queue.push(other);
                }
            }
        }
        seen
    }

    /// Checks one hallway plan's geometry; returns the rooms its hallway opens onto.
    fn check_plan(g: &GeneratedScene) -> BTreeSet<usize> {
        let l = &g.layout;
        let t = g.config.wall_thickness_m;
        assert!(
            l.rooms.len() <= MAX_ROOMS,
            "{}: {} rooms",
            g.name,
            l.rooms.len()
        );
        let total: f32 = l.rooms.iter().map(|r| r.rect.area()).sum();
        assert!(
            (total - l.outer.area()).abs() < 1e-3,
            "{}: rooms do not tile",
            g.name
        );
        for (i, a) in l.rooms.iter().enumerate() {
            for b in &l.rooms[i + 1..] {
                assert!(!a.rect.inflated(-1e-4).overlaps(&b.rect), "{}", g.name);
            }
            if a.kind != RoomKind::Hallway {
                assert!(
                    a.rect.size().min_element() >= 2.4 - 1e-4,
                    "{}: {a:?}",
                    g.name
                );
            }
        }
        assert_eq!(
            l.doors.len(),
            l.rooms.len() - 1,
            "{}: a tree of doors",
            g.name
        );
        for d in &l.doors {
            assert!(d.width >= 2.0 * g.config.robot_radius_m + 0.2, "{d:?}");
            let o = d.opening(&l.walls, t);
            for &r in &d.rooms {
                // The whole opening lies on the room's boundary.
                let rect = l.rooms[r].rect;
                for p in [o.min, o.max, o.center()] {
                    assert!(
                        rect.inflated(t).contains(p),
                        "{}: door off room {r}",
                        g.name
                    );
                }
                assert!(rect.distance(d.center_point(&l.walls)) < 1e-4, "{}", g.name);
            }
        }
        assert_eq!(
            through_doors(l).len(),
            l.rooms.len(),
            "{}: every room through doors",
            g.name
        );
        let halls = hallways(l);
        assert_eq!(halls.len(), 1, "{}", g.name);
        let h = halls[0];
        let rect = l.rooms[h].rect;
        let clear = hallway_clear_width_m(&rect, t);
        assert!(
            (1.1..=1.6).contains(&clear),
            "{}: clear width {clear}",
            g.name
        );
        let (long, short) = (rect.size().max_element(), rect.size().min_element());
        assert!(long >= 3.5, "{}: hallway {long} m long", g.name);
        assert!(
            long / short >= HALLWAY_MIN_ASPECT - 1e-3,
            "{}: hallway {long} x {short} m",
            g.name
        );
        let onto: BTreeSet<usize> = l
            .doors
            .iter()
            .filter(|d| d.rooms.contains(&h))
            .flat_map(|d| d.rooms)
            .filter(|&r| r != h)
            .collect();
        assert!(onto.len() >= 2, "{}: hallway opens onto {onto:?}", g.name);
        onto
    }

    #[test]
    fn most_houses_have_a_long_narrow_hallway_that_several_rooms_open_onto() {
        let mut with = 0;
        let mut onto = Vec::new();
        for seed in 0..50 {
            let g = scene(Preset::House, seed);
            let n = g.layout.rooms.len();
            assert!((5..=MAX_ROOMS).contains(&n), "house {seed}: {n} rooms");
            if hallways(&g.layout).is_empty() {
                continue;
            }
            with += 1;
            onto.push(check_plan(&g).len());
        }
        assert!(
            (30..50).contains(&with),
            "{with} of 50 houses with a hallway"
        );
        // Rooms on both sides: most hallways open onto three rooms or more.
        let many = onto.iter().filter(|&&k| k >= 3).count();
        assert!(many * 2 > onto.len(), "{onto:?}");
    }

    #[test]
    fn some_apartments_and_offices_have_a_hallway_kitchens_and_studios_none() {
        for (preset, lo, hi) in [(Preset::Apartment, 5, 25), (Preset::Office, 5, 25)] {
            let mut with = 0;
            for seed in 0..40 {
                let g = scene(preset, seed);
                if !hallways(&g.layout).is_empty() {
                    with += 1;
                    check_plan(&g);
                }
            }
            assert!((lo..=hi).contains(&with), "{preset}: {with} of 40");
        }
        for preset in [Preset::Kitchen, Preset::Studio] {
            assert!((0..40).all(|s| !preset.has_hallway(s)), "{preset}");
        }
        // The shipped scenes (assets/) have none, so they are what they were.
        assert!(!Preset::Apartment.has_hallway(1) && !Preset::Office.has_hallway(1));
    }

    /// The world floor footprints of the objects of `g` that block the robot (geometry in
    /// `[0.05, robot_height_m]`, no rug), with the name of their room.
    fn obstacles(g: &GeneratedScene) -> Vec<(Rect, String)> {
        g.objects
            .iter()
            .filter(|o| o.label != "rug")
            .filter_map(|o| {
                let pts: Vec<_> = o
                    .world_meshes()
                    .iter()
                    .flat_map(|m| m.positions.clone())
                    .collect();
                let lo = pts.iter().fold(pts[0], |a, p| a.min(*p));
                let hi = pts.iter().fold(pts[0], |a, p| a.max(*p));
                let blocks = lo.z <= g.config.robot_height_m && hi.z >= 0.05;
                blocks.then(|| (Rect::new(lo.truncate(), hi.truncate()), o.room.clone()))
            })
            .collect()
    }

    #[test]
    fn hallway_furniture_leaves_the_robot_room_to_pass_and_every_room_is_reachable() {
        let mut furnished = 0;
        for seed in 0..50 {
            let g = scene(Preset::House, seed);
            let l = &g.layout;
            let Some(&h) = hallways(l).first() else {
                continue;
            };
            let c = &g.config;
            let interior = l.rooms[h].rect.inflated(-c.wall_thickness_m / 2.0);
            let clear = interior.size().min_element();
            let blocking = obstacles(&g);
            for (fp, _) in blocking.iter().filter(|(_, room)| *room == l.rooms[h].name) {
                furnished += 1;
                assert!(
                    interior.inflated(1e-3).contains_rect(fp),
                    "house {seed}: {fp:?}"
                );
                // It stands by a long wall and leaves the robot's diameter and a margin
                // free on the other side (1 cm for leaves reaching out of a plant's box).
                let (below, above) = (fp.min.y - interior.min.y, interior.max.y - fp.max.y);
                assert!(
                    below.max(above) >= 2.0 * c.robot_radius_m + HALLWAY_PASSAGE_M - 0.01,
                    "house {seed}: {fp:?} leaves {below} and {above} m of a {clear} m hallway"
                );
                assert!(
                    below.min(above) < 0.25,
                    "house {seed}: {fp:?} stands out in the hallway"
                );
            }
            // The generator's grid check with the robot's footprint: from the first room every
            // room, every door and the whole length of the hallway are reached.
            let r = c.robot_radius_m;
            let mut grid = OccupancyGrid::new(l.outer.inflated(c.wall_thickness_m), 0.05);
            for w in l.wall_pieces(c.wall_thickness_m) {
                grid.block_rect(w, r);
            }
            for (fp, _) in &blocking {
                grid.block_rect(*fp, r);
            }
            let start = grid.free_cell_near_center(l.rooms[0].rect).unwrap();
            let reached = grid.flood_fill(start);
            for room in &l.rooms {
                let area = grid.reached_area(&reached, room.rect);
                assert!(area >= 1.0, "house {seed}: {} reached {area} m2", room.name);
            }
            for d in &l.doors {
                let (i, j) = grid.cell_of(d.center_point(&l.walls)).unwrap();
                assert!(reached[j * grid.nx + i], "house {seed}: door {d:?}");
            }
            // Along the hallway end to end: every cross-section holds a reached cell.
            let mut x = interior.min.x + r + 0.05;
            while x < interior.max.x - r - 0.05 {
                let across = Rect::new(
                    Vec2::new(x - 0.03, interior.min.y),
                    Vec2::new(x + 0.03, interior.max.y),
                );
                assert!(
                    grid.reached_area(&reached, across) > 0.0,
                    "house {seed}: the hallway is cut at x = {x}"
                );
                x += 0.05;
            }
        }
        assert!(furnished > 0, "no hallway holds furniture");
    }

    #[test]
    fn generation_with_a_hallway_is_deterministic() {
        let seed = (0..50).find(|&s| Preset::House.has_hallway(s)).unwrap();
        assert_eq!(scene(Preset::House, seed), scene(Preset::House, seed));
    }
}
