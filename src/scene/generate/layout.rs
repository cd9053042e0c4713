//! Room layouts: a rectangular floor plan split into rooms (binary space partition), walls
//! along the splits with door openings, one door per split so every room is connected; or,
//! when the room kinds hold a [`RoomKind::Hallway`], a plan with a hallway that rows of rooms
//! open onto ([`super::hallway`]).
//!
//! Entry points: [`Layout::generate`], [`Layout`], [`Room`], [`Door`], [`Rect`].
//!
//! Coordinates are the usanet world frame (Z-up, metres); the plan spans
//! `[0, width] x [0, depth]` on the floor `z = 0`; room rectangles are given between wall
//! centre lines.

use rand::Rng;

use crate::math::Vec2;

use super::preset::{GeneratorConfig, RoomKind};

/// An axis-aligned rectangle on the floor plane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rect {
    /// Lower corner (x, y).
    pub min: Vec2,
    /// Upper corner (x, y).
    pub max: Vec2,
}

impl Rect {
    /// A rectangle from its corners.
    pub fn new(min: Vec2, max: Vec2) -> Self {
        Self { min, max }
    }

    /// A rectangle of `size` centred at `center`.
    pub fn centered(center: Vec2, size: Vec2) -> Self {
        Self::new(center - 0.5 * size, center + 0.5 * size)
    }

    /// Width (x) and depth (y).
    pub fn size(&self) -> Vec2 {
        self.max - self.min
    }

    /// The centre point.
    pub fn center(&self) -> Vec2 {
        0.5 * (self.min + self.max)
    }

    /// Area in square metres.
    pub fn area(&self) -> f32 {
        let s = self.size();
        s.x * s.y
    }

    /// This rectangle grown by `margin` on every side (shrunk when negative).
    pub fn inflated(&self, margin: f32) -> Self {
        Self::new(
            self.min - Vec2::splat(margin),
            self.max + Vec2::splat(margin),
        )
    }

    /// Whether the interiors overlap.
    pub fn overlaps(&self, other: &Rect) -> bool {
        self.min.x < other.max.x
            && other.min.x < self.max.x
            && self.min.y < other.max.y
            && other.min.y < self.max.y
    }

    /// Whether `other` lies inside this rectangle (boundaries included).
    pub fn contains_rect(&self, other: &Rect) -> bool {
        other.min.x >= self.min.x
            && other.min.y >= self.min.y
            && other.max.x <= self.max.x
            && other.max.y <= self.max.y
    }

    /// Whether `p` lies inside (boundary included).
    pub fn contains(&self, p: Vec2) -> bool {
        p.x >= self.min.x && p.y >= self.min.y && p.x <= self.max.x && p.y <= self.max.y
    }

    /// The distance from `p` to the rectangle (0 inside).
    pub fn distance(&self, p: Vec2) -> f32 {
        let d = (self.min - p).max(p - self.max).max(Vec2::ZERO);
        d.length()
    }
}

/// One room: its kind and its rectangle between wall centre lines.
#[derive(Clone, Debug, PartialEq)]
pub struct Room {
    /// What the room is for.
    pub kind: RoomKind,
    /// Unique name such as `bedroom_2`.
    pub name: String,
    /// The rectangle between wall centre lines.
    pub rect: Rect,
}

/// A straight wall along an axis: `along_x` walls lie on `y = offset` from `x = from` to
/// `x = to` (and the other way round for walls along Y).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Wall {
    /// Whether the wall runs parallel to the X axis.
    pub along_x: bool,
    /// The fixed coordinate of its centre line (y for walls along X).
    pub offset: f32,
    /// Start of the wall along its axis.
    pub from: f32,
    /// End of the wall along its axis.
    pub to: f32,
}

/// A door opening in a wall between two rooms.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Door {
    /// Index into [`Layout::walls`] of the wall holding the opening.
    pub wall: usize,
    /// Centre of the opening along the wall's axis.
    pub center: f32,
    /// Clear width of the opening (metres).
    pub width: f32,
    /// The two rooms the door connects (indices into [`Layout::rooms`]).
    pub rooms: [usize; 2],
}

/// A floor plan: rooms, walls and doors.
#[derive(Clone, Debug, PartialEq)]
pub struct Layout {
    /// The outer rectangle of the plan (wall centre lines).
    pub outer: Rect,
    /// The rooms; together they tile `outer`.
    pub rooms: Vec<Room>,
    /// The walls: the four outer walls first, then the inner walls (one per split of the
    /// partition; with a hallway also its long walls and those between the rooms along it).
    pub walls: Vec<Wall>,
    /// The doors, one fewer than the rooms, so the rooms form a connected tree (a wall may
    /// hold several: a hallway's long wall holds a door to every room along it).
    pub doors: Vec<Door>,
}

impl Door {
    /// The opening as a rectangle on the floor plane (the wall's thickness across).
    pub fn opening(&self, walls: &[Wall], thickness: f32) -> Rect {
        let w = walls[self.door_wall_index(walls)];
        let (a, b) = (
            self.center - self.width / 2.0,
            self.center + self.width / 2.0,
        );
        if w.along_x {
            Rect::new(
                Vec2::new(a, w.offset - thickness / 2.0),
                Vec2::new(b, w.offset + thickness / 2.0),
            )
        } else {
            Rect::new(
                Vec2::new(w.offset - thickness / 2.0, a),
                Vec2::new(w.offset + thickness / 2.0, b),
            )
        }
    }

    fn door_wall_index(&self, walls: &[Wall]) -> usize {
        self.wall.min(walls.len().saturating_sub(1))
    }

    /// The centre of the opening on the floor plane.
    pub fn center_point(&self, walls: &[Wall]) -> Vec2 {
        let w = walls[self.door_wall_index(walls)];
        if w.along_x {
            Vec2::new(self.center, w.offset)
        } else {
            Vec2::new(w.offset, self.center)
        }
    }
}

impl Wall {
    /// The solid pieces of this wall as floor-plane rectangles of `thickness`, with the
    /// `openings` (centre, width along the wall) cut out.
    pub fn solid_pieces(&self, openings: &[(f32, f32)], thickness: f32) -> Vec<Rect> {
        let mut cuts: Vec<(f32, f32)> = openings
            .iter()
            .map(|&(c, w)| (c - w / 2.0, c + w / 2.0))
            .collect();
        cuts.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut pieces = Vec::new();
        let mut start = self.from - thickness / 2.0;
        let end = self.to + thickness / 2.0;
        for (a, b) in cuts {
            if a > start {
                pieces.push((start, a));
            }
            start = start.max(b);
        }
        if end > start {
            pieces.push((start, end));
        }
        pieces
            .into_iter()
            .map(|(a, b)| self.rect(a, b, thickness))
            .collect()
    }

    /// The floor-plane rectangle of the part of the wall from `a` to `b` along its axis.
    pub fn rect(&self, a: f32, b: f32, thickness: f32) -> Rect {
        let (o0, o1) = (self.offset - thickness / 2.0, self.offset + thickness / 2.0);
        if self.along_x {
            Rect::new(Vec2::new(a, o0), Vec2::new(b, o1))
        } else {
            Rect::new(Vec2::new(o0, a), Vec2::new(o1, b))
        }
    }
}

/// A split made while partitioning: the new wall and the leaves on either side.
pub(super) struct Split {
    wall: Wall,
    side_a: Vec<usize>,
    side_b: Vec<usize>,
}

/// Margin between a door opening and the end of the wall stretch shared by its two rooms.
pub(super) const DOOR_MARGIN_M: f32 = 0.25;

/// Why one partition attempt failed (the caller retries with fresh random draws).
#[derive(Debug)]
pub(crate) struct Retry;

impl Layout {
    /// One random layout for `rooms` (room kinds, largest first) in a plan of `size`; with a
    /// [`RoomKind::Hallway`] among them, a plan with that hallway ([`super::hallway`]).
    ///
    /// Fails (to be retried with new random draws) when the rooms do not fit with at least
    /// `min_room_m` per side or two neighbouring rooms share too little wall for a door.
    pub(crate) fn generate<R: Rng>(
        rng: &mut R,
        config: &GeneratorConfig,
        size: Vec2,
        kinds: &[RoomKind],
        min_room_m: f32,
    ) -> Result<Layout, Retry> {
        if kinds.contains(&RoomKind::Hallway) {
            return super::hallway::generate(rng, config, size, kinds, min_room_m);
        }
        let outer = Rect::new(Vec2::ZERO, size);
        let mut leaves = Vec::new();
        let mut splits = Vec::new();
        partition(
            rng,
            outer,
            kinds.len(),
            min_room_m,
            &mut leaves,
            &mut splits,
        )?;
        let mut walls = outer_walls(size);
        let mut doors = Vec::new();
        split_doors(rng, config, &leaves, &splits, &mut walls, &mut doors)?;
        // Largest leaf gets the first (main) room kind, and so on.
        let mut assigned = vec![kinds[0]; leaves.len()];
        let all: Vec<usize> = (0..leaves.len()).collect();
        assign_by_area(&leaves, &all, kinds, &mut assigned);
        Ok(Layout {
            outer,
            rooms: name_rooms(&leaves, &assigned),
            walls,
            doors,
        })
    }

    /// The floor-plane rectangles of all solid wall pieces (openings cut out).
    pub fn wall_pieces(&self, thickness: f32) -> Vec<Rect> {
        self.walls
            .iter()
            .enumerate()
            .flat_map(|(i, w)| {
                let openings: Vec<(f32, f32)> = self
                    .doors
                    .iter()
                    .filter(|d| d.wall == i)
                    .map(|d| (d.center, d.width))
                    .collect();
                w.solid_pieces(&openings, thickness)
            })
            .collect()
    }

    /// The index of the room containing `p`, if any.
    pub fn room_at(&self, p: Vec2) -> Option<usize> {
        self.rooms.iter().position(|r| r.rect.contains(p))
    }
}

/// The four outer walls of a plan of `size` (south, north, west, east).
pub(super) fn outer_walls(size: Vec2) -> Vec<Wall> {
    vec![
        Wall {
            along_x: true,
            offset: 0.0,
            from: 0.0,
            to: size.x,
        },
        Wall {
            along_x: true,
            offset: size.y,
            from: 0.0,
            to: size.x,
        },
        Wall {
            along_x: false,
            offset: 0.0,
            from: 0.0,
            to: size.y,
        },
        Wall {
            along_x: false,
            offset: size.x,
            from: 0.0,
            to: size.y,
        },
    ]
}

/// One wall per split and one door in it between two leaves on either side that share at
/// least a door and its margins of that wall (drawn at random among such pairs).
pub(super) fn split_doors<R: Rng>(
    rng: &mut R,
    config: &GeneratorConfig,
    leaves: &[Rect],
    splits: &[Split],
    walls: &mut Vec<Wall>,
    doors: &mut Vec<Door>,
) -> Result<(), Retry> {
    let need = config.door_width_m + 2.0 * DOOR_MARGIN_M;
    for split in splits {
        let w = split.wall;
        let mut candidates = Vec::new();
        for &a in &split.side_a {
            for &b in &split.side_b {
                let (ra, rb): (Rect, Rect) = (leaves[a], leaves[b]);
                let (touch_a, touch_b, lo, hi) = if w.along_x {
                    (
                        ra.max.y == w.offset,
                        rb.min.y == w.offset,
                        ra.min.x.max(rb.min.x),
                        ra.max.x.min(rb.max.x),
                    )
                } else {
                    (
                        ra.max.x == w.offset,
                        rb.min.x == w.offset,
                        ra.min.y.max(rb.min.y),
                        ra.max.y.min(rb.max.y),
                    )
                };
                if touch_a && touch_b && hi - lo >= need {
                    candidates.push((a, b, lo, hi));
                }
            }
        }
        if candidates.is_empty() {
            return Err(Retry);
        }
        let (a, b, lo, hi) = candidates[rng.random_range(0..candidates.len())];
        walls.push(w);
        doors.push(Door {
            wall: walls.len() - 1,
            center: door_center(rng, config, lo, hi),
            width: config.door_width_m,
            rooms: [a, b],
        });
    }
    Ok(())
}

/// A random door centre on the shared stretch `[lo, hi]` of a wall, keeping the door and its
/// margins on it (the middle when the stretch is just long enough), rounded to 1 cm.
pub(super) fn door_center<R: Rng>(rng: &mut R, config: &GeneratorConfig, lo: f32, hi: f32) -> f32 {
    let half = config.door_width_m / 2.0 + DOOR_MARGIN_M;
    let center = if hi - lo > 2.0 * half {
        rng.random_range(lo + half..hi - half)
    } else {
        0.5 * (lo + hi)
    };
    (center * 100.0).round() / 100.0
}

/// Gives the leaves `of` (indices into `leaves`) the `kinds` in order of decreasing area (ties
/// by index): the largest leaf the first kind, and so on.
pub(super) fn assign_by_area(
    leaves: &[Rect],
    of: &[usize],
    kinds: &[RoomKind],
    assigned: &mut [RoomKind],
) {
    let mut order = of.to_vec();
    order.sort_by(|&i, &j| {
        leaves[j]
            .area()
            .total_cmp(&leaves[i].area())
            .then(i.cmp(&j))
    });
    for (&leaf, &kind) in order.iter().zip(kinds) {
        assigned[leaf] = kind;
    }
}

/// The rooms of `leaves` with their kinds, named `<kind>` and then `<kind>_2`, `<kind>_3`.
pub(super) fn name_rooms(leaves: &[Rect], assigned: &[RoomKind]) -> Vec<Room> {
    leaves
        .iter()
        .zip(assigned)
        .enumerate()
        .map(|(i, (rect, &kind))| {
            let same = assigned[..i].iter().filter(|&&k| k == kind).count();
            let name = if same == 0 {
                kind.name().to_string()
            } else {
                format!("{}_{}", kind.name(), same + 1)
            };
            Room {
                kind,
                name,
                rect: *rect,
            }
        })
        .collect()
}

/// Splits `rect` into `n` leaves, appending them to `leaves` and the splits to `splits`.
pub(super) fn partition<R: Rng>(
    rng: &mut R,
    rect: Rect,
    n: usize,
    min_room_m: f32,
    leaves: &mut Vec<Rect>,
    splits: &mut Vec<Split>,
) -> Result<Vec<usize>, Retry> {
    if n <= 1 {
        leaves.push(rect);
        return Ok(vec![leaves.len() - 1]);
    }
    let size = rect.size();
    let n_a = if n == 2 { 1 } else { rng.random_range(1..n) };
    let n_b = n - n_a;
    // Prefer cutting the longer side; fall back to the other.
    let mut axes = if size.x >= size.y {
        [true, false]
    } else {
        [false, true]
    };
    if rng.random_bool(0.2) {
        axes.swap(0, 1);
    }
    for cut_x in axes {
        let (lo, len) = if cut_x {
            (rect.min.x, size.x)
        } else {
            (rect.min.y, size.y)
        };
        let share = n_a as f32 / n as f32;
        let frac = (share + rng.random_range(-0.12..0.12)).clamp(0.2, 0.8);
        let at = ((lo + len * frac) * 10.0).round() / 10.0;
        let (len_a, len_b) = (at - lo, lo + len - at);
        let across = if cut_x { size.y } else { size.x };
        // Each side must hold its rooms at min_room_m per side along the cut direction or
        // across it.
        let fits = |l: f32, k: usize| {
            l >= min_room_m && (l * across) >= k as f32 * min_room_m * min_room_m * 1.3
        };
        if !fits(len_a, n_a) || !fits(len_b, n_b) {
            continue;
        }
        let (ra, rb, wall) = if cut_x {
            (
                Rect::new(rect.min, Vec2::new(at, rect.max.y)),
                Rect::new(Vec2::new(at, rect.min.y), rect.max),
                Wall {
                    along_x: false,
                    offset: at,
                    from: rect.min.y,
                    to: rect.max.y,
                },
            )
        } else {
            (
                Rect::new(rect.min, Vec2::new(rect.max.x, at)),
                Rect::new(Vec2::new(rect.min.x, at), rect.max),
                Wall {
                    along_x: true,
                    offset: at,
                    from: rect.min.x,
                    to: rect.max.x,
                },
            )
        };
        let side_a = partition(rng, ra, n_a, min_room_m, leaves, splits)?;
        let side_b = partition(rng, rb, n_b, min_room_m, leaves, splits)?;
        splits.push(Split {
            wall,
            side_a: side_a.clone(),
            side_b: side_b.clone(),
        });
        let mut all = side_a;
        all.extend(side_b);
        return Ok(all);
    }
    Err(Retry)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn layout(seed: u64) -> Layout {
        let config = GeneratorConfig::default();
        let kinds = [
            RoomKind::LivingRoom,
            RoomKind::Kitchen,
            RoomKind::Bedroom,
            RoomKind::Bedroom,
            RoomKind::Bathroom,
        ];
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        loop {
            if let Ok(l) = Layout::generate(&mut rng, &config, Vec2::new(11.0, 8.0), &kinds, 2.4) {
                return l;
            }
        }
    }

    #[test]
    fn rooms_tile_the_plan_without_overlap() {
        for seed in 0..30 {
            let l = layout(seed);
            assert_eq!(l.rooms.len(), 5);
            let total: f32 = l.rooms.iter().map(|r| r.rect.area()).sum();
            assert!((total - l.outer.area()).abs() < 1e-3);
            for (i, a) in l.rooms.iter().enumerate() {
                assert!(a.rect.size().min_element() >= 2.4 - 1e-4, "{:?}", a.rect);
                for b in &l.rooms[i + 1..] {
                    assert!(!a.rect.overlaps(&b.rect));
                }
            }
        }
    }

    #[test]
    fn doors_connect_all_rooms_and_lie_on_shared_walls() {
        for seed in 0..30 {
            let l = layout(seed);
            assert_eq!(l.doors.len(), l.rooms.len() - 1);
            // Union-find over doors: a tree connects everything.
            let mut parent: Vec<usize> = (0..l.rooms.len()).collect();
            fn find(p: &mut Vec<usize>, i: usize) -> usize {
                if p[i] != i {
                    let r = find(p, p[i]);
                    p[i] = r;
                }
                p[i]
            }
            for d in &l.doors {
                let c = d.center_point(&l.walls);
                for &r in &d.rooms {
                    let rect = l.rooms[r].rect;
                    // The opening and its full width lie on the room's boundary.
                    assert!(rect.distance(c) < 1e-4, "door {c} not on room {r}");
                }
                let (a, b) = (find(&mut parent, d.rooms[0]), find(&mut parent, d.rooms[1]));
                parent[a] = b;
                assert!(d.width >= 0.9);
            }
            let root = find(&mut parent, 0);
            assert!((0..l.rooms.len()).all(|i| find(&mut parent, i) == root));
        }
    }

    #[test]
    fn openings_are_cut_from_walls() {
        let w = Wall {
            along_x: true,
            offset: 2.0,
            from: 0.0,
            to: 5.0,
        };
        let pieces = w.solid_pieces(&[(1.5, 1.0), (4.0, 1.0)], 0.1);
        assert_eq!(pieces.len(), 3);
        assert_eq!(
            pieces[0],
            Rect::new(Vec2::new(-0.05, 1.95), Vec2::new(1.0, 2.05))
        );
        assert_eq!(pieces[1].min.x, 2.0);
        assert_eq!(pieces[1].max.x, 3.5);
        assert_eq!(pieces[2].max.x, 5.05);
    }
}
