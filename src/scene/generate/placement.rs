//! Furnishing rooms: furniture against walls (backs to the wall), groups (a kitchen counter
//! run, a table with chairs), items on top of others (a television on its stand, a computer on
//! a desk), never in front of a door, and only where every room stays reachable by the robot.
//!
//! Entry points: [`furnish`], [`Placed`].

use std::f32::consts::{FRAC_PI_2, PI};

use rand::Rng;

use crate::math::{Quat, Vec2, Vec3};

use super::furniture::{Furniture, FurnitureKind};
use super::layout::{Layout, Rect};
use super::preset::{GeneratorConfig, RoomKind};
use super::reachability::OccupancyGrid;

/// A piece of furniture placed in the world.
#[derive(Clone, Debug, PartialEq)]
pub struct Placed {
    /// The piece, in its local frame.
    pub furniture: Furniture,
    /// World position of the local origin (z is the height of the surface it stands on).
    pub position: Vec3,
    /// Rotation about +Z, radians (a multiple of a quarter turn).
    pub yaw: f32,
    /// Index of the room it is in.
    pub room: usize,
}

impl Placed {
    /// The world-frame floor footprint (axis-aligned: yaws are quarter turns).
    pub fn footprint(&self) -> Rect {
        footprint(self.position, self.yaw, self.furniture.size)
    }

    /// The world-frame floor footprints of its attachments (jackets in a closet).
    pub fn attachment_footprints(&self) -> Vec<Rect> {
        let q = Quat::from_rotation_z(self.yaw);
        self.furniture
            .attachments
            .iter()
            .filter_map(|a| {
                let mut pts = a
                    .meshes
                    .iter()
                    .flat_map(|m| &m.positions)
                    .map(|p| (self.position + q * *p).truncate());
                let first = pts.next()?;
                let (lo, hi) = pts.fold((first, first), |(lo, hi), p| (lo.min(p), hi.max(p)));
                Some(Rect::new(lo, hi))
            })
            .collect()
    }

    /// Whether any of its geometry lies within the robot's height band
    /// `[0.05, robot_height_m]` and it is no traversable rug.
    pub fn is_obstacle(&self, robot_height_m: f32) -> bool {
        if self.furniture.kind.is_traversable() {
            return false;
        }
        let (lo, hi) = z_range(&self.furniture);
        lo + self.position.z <= robot_height_m && hi + self.position.z >= 0.05
    }
}

fn z_range(f: &Furniture) -> (f32, f32) {
    f.meshes
        .iter()
        .flat_map(|m| &m.positions)
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p.z), hi.max(p.z))
        })
}

fn footprint(position: Vec3, yaw: f32, size: Vec3) -> Rect {
    let quarter = ((yaw / FRAC_PI_2).round() as i64).rem_euclid(2) == 1;
    let s = if quarter {
        Vec2::new(size.y, size.x)
    } else {
        Vec2::new(size.x, size.y)
    };
    Rect::centered(position.truncate(), s)
}

/// A wall side of a room: the back of the furniture faces that wall.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Side {
    South,
    North,
    West,
    East,
}

impl Side {
    const ALL: [Side; 4] = [Side::South, Side::North, Side::West, Side::East];

    /// Yaw turning local -Y (the back) towards this wall.
    fn yaw(self) -> f32 {
        match self {
            Side::South => 0.0,
            Side::North => PI,
            Side::West => -FRAC_PI_2,
            Side::East => FRAC_PI_2,
        }
    }

    fn opposite(self) -> Side {
        match self {
            Side::South => Side::North,
            Side::North => Side::South,
            Side::West => Side::East,
            Side::East => Side::West,
        }
    }

    /// Length of this side of `interior`.
    fn length(self, interior: &Rect) -> f32 {
        match self {
            Side::South | Side::North => interior.size().x,
            Side::West | Side::East => interior.size().y,
        }
    }
}

/// Gap between a piece's back and the wall.
const WALL_GAP_M: f32 = 0.02;
/// Minimum gap between two pieces.
const PIECE_GAP_M: f32 = 0.04;
/// How far in front of a door (into each room) nothing may stand.
const DOOR_CLEAR_DEPTH_M: f32 = 1.0;
/// Extra width kept clear on either side of a door.
const DOOR_CLEAR_SIDE_M: f32 = 0.3;
/// Grid resolution of the reachability check.
const GRID_CELL_M: f32 = 0.05;
/// The robot must be able to get this close to every obstacle piece (beyond its radius).
const APPROACH_M: f32 = 0.5;
/// Random positions tried per piece.
const TRIES: usize = 30;
/// What a hallway's furniture leaves clear across it beyond the robot's diameter, metres.
pub const HALLWAY_PASSAGE_M: f32 = 0.2;

struct Furnisher<'a, R: Rng> {
    rng: &'a mut R,
    config: &'a GeneratorConfig,
    layout: &'a Layout,
    walls: Vec<Rect>,
    door_zones: Vec<Rect>,
    placed: Vec<Placed>,
}

/// Furnishes every room of `layout`; returns the placed pieces in placement order.
pub fn furnish<R: Rng>(rng: &mut R, config: &GeneratorConfig, layout: &Layout) -> Vec<Placed> {
    let door_zones = furnish_zones(layout, config);
    let mut f = Furnisher {
        rng,
        config,
        walls: layout.wall_pieces(config.wall_thickness_m),
        layout,
        door_zones,
        placed: Vec::new(),
    };
    for room in 0..layout.rooms.len() {
        f.furnish_room(room);
    }
    f.placed
}

fn furnish_zones(layout: &Layout, config: &GeneratorConfig) -> Vec<Rect> {
    let t = config.wall_thickness_m;
    layout
        .doors
        .iter()
        .map(|d| {
            let o = d.opening(&layout.walls, t);
            let w = layout.walls[d.wall];
            if w.along_x {
                Rect::new(
                    o.min - Vec2::new(DOOR_CLEAR_SIDE_M, DOOR_CLEAR_DEPTH_M),
                    o.max + Vec2::new(DOOR_CLEAR_SIDE_M, DOOR_CLEAR_DEPTH_M),
                )
            } else {
                Rect::new(
                    o.min - Vec2::new(DOOR_CLEAR_DEPTH_M, DOOR_CLEAR_SIDE_M),
                    o.max + Vec2::new(DOOR_CLEAR_DEPTH_M, DOOR_CLEAR_SIDE_M),
                )
            }
        })
        .collect()
}

impl<R: Rng> Furnisher<'_, R> {
    fn interior(&self, room: usize) -> Rect {
        self.layout.rooms[room]
            .rect
            .inflated(-self.config.wall_thickness_m / 2.0)
    }

    fn chance(&mut self, p: f64) -> bool {
        self.rng
            .random_bool((p * f64::from(self.config.furniture_density)).clamp(0.0, 1.0))
    }

    fn build(&mut self, kind: FurnitureKind) -> Furniture {
        kind.build(self.rng)
    }

    /// Whether `candidate` may stand at its footprint in `room` (geometry only).
    fn fits(&self, room: usize, candidate: &Placed, ignore: &[usize]) -> bool {
        let fp = candidate.footprint();
        if !self.interior(room).contains_rect(&fp) {
            return false;
        }
        let height = self.config.robot_height_m;
        let obstacle = candidate.is_obstacle(height);
        let traversable = candidate.furniture.kind.is_traversable();
        if (obstacle || traversable) && self.door_zones.iter().any(|z| z.overlaps(&fp)) {
            return false;
        }
        if traversable {
            return !self
                .placed
                .iter()
                .any(|p| p.furniture.kind.is_traversable() && p.footprint().overlaps(&fp));
        }
        let elevated = !obstacle;
        self.placed.iter().enumerate().all(|(i, p)| {
            ignore.contains(&i)
                || p.furniture.kind.is_traversable()
                // Wall cabinets only clash with each other; floor pieces only with floor pieces.
                || (p.is_obstacle(height) == elevated)
                || !p.footprint().inflated(PIECE_GAP_M).overlaps(&fp)
        })
    }

    /// Whether every room is reachable and every obstacle approachable with the current pieces.
    fn reachable(&self) -> bool {
        let r = self.config.robot_radius_m + GRID_CELL_M;
        let mut grid = OccupancyGrid::new(
            self.layout.outer.inflated(self.config.wall_thickness_m),
            GRID_CELL_M,
        );
        for w in &self.walls {
            grid.block_rect(*w, r);
        }
        let height = self.config.robot_height_m;
        for p in self.placed.iter().filter(|p| p.is_obstacle(height)) {
            grid.block_rect(p.footprint(), r);
        }
        let Some(start) = grid.free_cell_near_center(self.interior(0)) else {
            return false;
        };
        let reached = grid.flood_fill(start);
        let rooms_ok = self.layout.rooms.iter().all(|room| {
            let interior = room.rect.inflated(-self.config.wall_thickness_m / 2.0);
            grid.reached_area(&reached, interior) >= (0.25 * interior.area()).min(2.0)
        });
        let doors_ok = self.layout.doors.iter().all(|d| {
            let c = d.center_point(&self.layout.walls);
            grid.cell_of(c)
                .is_some_and(|(i, j)| reached[j * grid.nx + i])
        });
        let pieces_ok = self
            .placed
            .iter()
            .filter(|p| p.is_obstacle(height))
            .all(|p| {
                std::iter::once(p.footprint())
                    .chain(p.attachment_footprints())
                    .all(|fp| grid.reaches_near(&reached, fp, r + APPROACH_M))
            });
        rooms_ok && doors_ok && pieces_ok
    }

    /// Adds `group` if every piece fits and reachability holds; returns the first index.
    fn commit(&mut self, group: Vec<Placed>, ignore: &[usize]) -> Option<usize> {
        let start = self.placed.len();
        for p in group {
            // Members of one group (a counter run) may touch each other.
            let mut ignore = ignore.to_vec();
            ignore.extend(start..self.placed.len());
            if !self.fits(p.room, &p, &ignore) {
                self.placed.truncate(start);
                return None;
            }
            self.placed.push(p);
        }
        if self.reachable() {
            Some(start)
        } else {
            self.placed.truncate(start);
            None
        }
    }

    /// The pose of a piece of `size` with its back against `side` of the room interior, at
    /// `along` (0..1) of the free stretch of that wall.
    fn wall_pose(&self, room: usize, side: Side, size: Vec3, along: f32) -> Option<(Vec3, f32)> {
        let i = self.interior(room);
        let (w, d) = (size.x, size.y);
        let len = side.length(&i);
        if w > len {
            return None;
        }
        let off = along * (len - w) + w / 2.0;
        let p = match side {
            Side::South => Vec2::new(i.min.x + off, i.min.y + WALL_GAP_M + d / 2.0),
            Side::North => Vec2::new(i.max.x - off, i.max.y - WALL_GAP_M - d / 2.0),
            Side::West => Vec2::new(i.min.x + WALL_GAP_M + d / 2.0, i.max.y - off),
            Side::East => Vec2::new(i.max.x - WALL_GAP_M - d / 2.0, i.min.y + off),
        };
        Some((p.extend(0.0), side.yaw()))
    }

    /// Places a group of pieces side by side (local +X order) against a wall.
    fn against_wall_group(
        &mut self,
        room: usize,
        pieces: Vec<Furniture>,
        side: Option<Side>,
    ) -> Option<(usize, Side)> {
        let total_w: f32 = pieces.iter().map(|f| f.size.x).sum();
        let max_d = pieces.iter().map(|f| f.size.y).fold(0.0, f32::max);
        for _ in 0..TRIES {
            let s = side.unwrap_or(Side::ALL[self.rng.random_range(0..4)]);
            let along = self.rng.random_range(0.0..1.0f32);
            let Some((center, yaw)) =
                self.wall_pose(room, s, Vec3::new(total_w, max_d, 0.0), along)
            else {
                continue;
            };
            let q = Quat::from_rotation_z(yaw);
            let mut x = -total_w / 2.0;
            let mut group = Vec::new();
            for f in &pieces {
                // Align every piece's back with the group's back.
                let local = Vec3::new(x + f.size.x / 2.0, -max_d / 2.0 + f.size.y / 2.0, 0.0);
                x += f.size.x;
                group.push(Placed {
                    furniture: f.clone(),
                    position: snap(center + q * local),
                    yaw,
                    room,
                });
            }
            if let Some(i) = self.commit(group, &[]) {
                return Some((i, s));
            }
        }
        None
    }

    fn against_wall(
        &mut self,
        room: usize,
        f: Furniture,
        side: Option<Side>,
    ) -> Option<(usize, Side)> {
        self.against_wall_group(room, vec![f], side)
    }

    fn kind_against_wall(&mut self, room: usize, kind: FurnitureKind) -> Option<(usize, Side)> {
        let f = self.build(kind);
        self.against_wall(room, f, None)
    }

    /// Places `f` on top of piece `anchor`, offset `dx` along the anchor's local X.
    fn on_top(&mut self, anchor: usize, f: Furniture, dx: f32) -> Option<usize> {
        let a = &self.placed[anchor];
        if f.size.x + 2.0 * dx.abs() > a.furniture.size.x + 1e-3
            || f.size.y > a.furniture.size.y + 1e-3
        {
            return None;
        }
        let q = Quat::from_rotation_z(a.yaw);
        let pos = a.position + q * Vec3::new(dx, 0.0, 0.0) + Vec3::new(0.0, 0.0, a.furniture.top_z);
        let p = Placed {
            furniture: f,
            position: snap(pos),
            yaw: a.yaw,
            room: a.room,
        };
        // The anchor is the only piece it may overlap.
        self.commit(vec![p], &[anchor])
    }

    /// Places `f` in front of piece `anchor` at `gap`, facing it when `facing`.
    fn in_front(
        &mut self,
        anchor: usize,
        f: Furniture,
        gap: f32,
        dx: f32,
        facing: bool,
    ) -> Option<usize> {
        let a = &self.placed[anchor];
        let q = Quat::from_rotation_z(a.yaw);
        let local = Vec3::new(dx, a.furniture.size.y / 2.0 + gap + f.size.y / 2.0, 0.0);
        let yaw = if facing { wrap(a.yaw + PI) } else { a.yaw };
        let p = Placed {
            furniture: f,
            position: snap(a.position.truncate().extend(0.0) + q * local),
            yaw,
            room: a.room,
        };
        self.commit(vec![p], &[])
    }

    /// Places `f` anywhere in the room interior (rotated a quarter turn or not), keeping
    /// `margin` free around it; returns its index.
    fn free_standing(&mut self, room: usize, f: Furniture, margin: f32) -> Option<usize> {
        let interior = self.interior(room);
        for _ in 0..TRIES {
            let yaw = if self.rng.random_bool(0.5) {
                0.0
            } else {
                FRAC_PI_2
            };
            let fp = footprint(Vec3::ZERO, yaw, f.size).inflated(margin);
            let s = fp.size();
            let room_s = interior.size();
            if s.x > room_s.x || s.y > room_s.y {
                continue;
            }
            let x = interior.min.x + s.x / 2.0 + self.rng.random_range(0.0..=(room_s.x - s.x));
            let y = interior.min.y + s.y / 2.0 + self.rng.random_range(0.0..=(room_s.y - s.y));
            let p = Placed {
                furniture: f.clone(),
                position: snap(Vec3::new(x, y, 0.0)),
                yaw,
                room,
            };
            let grown = Placed {
                furniture: Furniture {
                    size: Vec3::new(f.size.x + 2.0 * margin, f.size.y + 2.0 * margin, f.size.z),
                    ..f.clone()
                },
                ..p.clone()
            };
            if !self.fits(room, &grown, &[]) {
                continue;
            }
            if let Some(i) = self.commit(vec![p], &[]) {
                return Some(i);
            }
        }
        None
    }

    /// A table with chairs around it (chairs facing the table).
    fn table_with_chairs(
        &mut self,
        room: usize,
        table: FurnitureKind,
        chair: FurnitureKind,
        max_per_side: usize,
    ) {
        let t = self.build(table);
        let sample = self.build(chair);
        let margin = sample.size.y + 0.1;
        let Some(ti) = self.free_standing(room, t, margin) else {
            return;
        };
        let (tw, td) = (
            self.placed[ti].furniture.size.x,
            self.placed[ti].furniture.size.y,
        );
        let per_side = ((tw / (sample.size.x + 0.15)) as usize).clamp(1, max_per_side);
        let anchor = self.placed[ti].clone();
        let q = Quat::from_rotation_z(anchor.yaw);
        for k in 0..per_side {
            let x = -tw / 2.0 + tw * (k as f32 + 0.5) / per_side as f32;
            for front in [false, true] {
                let c = self.build(chair);
                let off = td / 2.0 + 0.06 + c.size.y / 2.0;
                let (local, yaw) = if front {
                    (Vec3::new(x, off, 0.0), wrap(anchor.yaw + PI))
                } else {
                    (Vec3::new(x, -off, 0.0), anchor.yaw)
                };
                let p = Placed {
                    furniture: c,
                    position: snap(anchor.position + q * local),
                    yaw,
                    room,
                };
                let _ = self.commit(vec![p], &[]);
            }
        }
        if td > 0.0 && self.chance(0.5) {
            for end in [-1.0f32, 1.0] {
                let c = self.build(chair);
                let off = tw / 2.0 + 0.06 + c.size.y / 2.0;
                let yaw = wrap(anchor.yaw + end * FRAC_PI_2);
                let p = Placed {
                    furniture: c,
                    position: snap(anchor.position + q * Vec3::new(end * off, 0.0, 0.0)),
                    yaw,
                    room,
                };
                let _ = self.commit(vec![p], &[]);
            }
        }
    }

    /// A desk against a wall with a computer on it and an office chair in front.
    fn workstation(&mut self, room: usize) -> bool {
        let Some((desk, _)) = self.kind_against_wall(room, FurnitureKind::Desk) else {
            return false;
        };
        self.equip_desk(desk);
        true
    }

    /// A free-standing desk with a computer and an office chair, away from the walls.
    fn island_workstation(&mut self, room: usize) {
        let desk = self.build(FurnitureKind::Desk);
        if let Some(d) = self.free_standing(room, desk, 0.9) {
            self.equip_desk(d);
        }
    }

    /// A computer at the right end of placed desk `desk` and an office chair in front of it.
    fn equip_desk(&mut self, desk: usize) {
        let pc = self.build(FurnitureKind::Computer);
        let dx = (self.placed[desk].furniture.size.x - pc.size.x) / 2.0 - 0.02;
        let _ = self.on_top(desk, pc, dx.max(0.0));
        let chair = self.build(FurnitureKind::OfficeChair);
        let _ = self.in_front(desk, chair, 0.05, 0.1, true);
    }

    /// A kitchen counter run (counters, sink, stove) with a refrigerator at one end, wall
    /// cabinets above the counters and sometimes a microwave.
    fn kitchen_run(&mut self, room: usize, stove: bool) {
        let (run, fridge_placed) = self.counter_run(room, stove);
        if !fridge_placed {
            let _ = self.kind_against_wall(room, FurnitureKind::Refrigerator);
        }
        let Some(first) = run else {
            return;
        };
        let end = self.placed.len();
        let counters: Vec<usize> = (first..end)
            .filter(|&i| self.placed[i].furniture.kind == FurnitureKind::KitchenCounter)
            .collect();
        for &c in &counters {
            self.wall_cabinet_above(c);
        }
        if let Some(&c) = counters.first()
            && self.chance(0.7)
        {
            let m = self.build(FurnitureKind::Microwave);
            let _ = self.on_top(c, m, 0.0);
        }
    }

    /// The counter run against the first wall of a random order that takes it; returns the
    /// index of its first piece (`None`: no wall took one) and whether it has the refrigerator.
    fn counter_run(&mut self, room: usize, stove: bool) -> (Option<usize>, bool) {
        let interior = self.interior(room);
        let mut sides = Side::ALL;
        for k in (1..sides.len()).rev() {
            sides.swap(k, self.rng.random_range(0..=k));
        }
        for side in sides {
            let len = side.length(&interior) - 0.1;
            let Some((pieces, with_fridge)) = self.counter_pieces(len, stove) else {
                continue;
            };
            if let Some((first, _)) = self.against_wall_group(room, pieces, Some(side)) {
                return (Some(first), with_fridge);
            }
        }
        (None, false)
    }

    /// The pieces of a counter run for a wall of `len` metres, in order: a sink (with a
    /// counter and a stove when `stove`), up to three more counters, a refrigerator at one end
    /// when there is room for it; `None` when they do not fit. Returns whether the
    /// refrigerator is in.
    fn counter_pieces(&mut self, len: f32, stove: bool) -> Option<(Vec<Furniture>, bool)> {
        let fridge = self.build(FurnitureKind::Refrigerator);
        let mut middle = vec![self.build(FurnitureKind::Sink)];
        if stove {
            middle.push(self.build(FurnitureKind::KitchenCounter));
            middle.push(self.build(FurnitureKind::Stove));
        }
        let width = |v: &[Furniture]| v.iter().map(|f| f.size.x).sum::<f32>();
        let with_fridge = width(&middle) + fridge.size.x + 0.6 <= len;
        let budget = if with_fridge {
            len - fridge.size.x
        } else {
            len
        };
        for _ in 0..3 {
            let c = self.build(FurnitureKind::KitchenCounter);
            if width(&middle) + c.size.x <= budget * 0.9 {
                middle.insert(0, c);
            }
        }
        if width(&middle) > budget {
            return None;
        }
        let mut pieces = middle;
        if with_fridge {
            pieces.insert(0, fridge);
        }
        if self.rng.random_bool(0.5) {
            pieces.reverse();
        }
        Some((pieces, with_fridge))
    }

    /// A wall cabinet above placed counter `counter` (narrowed to its width), back to the
    /// same wall.
    fn wall_cabinet_above(&mut self, counter: usize) {
        let mut cab = self.build(FurnitureKind::Cabinet);
        let cw = self.placed[counter].furniture.size.x;
        if cab.size.x > cw {
            cab = scaled_width(cab, cw);
        }
        let a = self.placed[counter].clone();
        let q = Quat::from_rotation_z(a.yaw);
        let back = -a.furniture.size.y / 2.0 + cab.size.y / 2.0;
        let p = Placed {
            furniture: cab,
            position: snap(a.position + q * Vec3::new(0.0, back, 0.0)),
            yaw: a.yaw,
            room: a.room,
        };
        let _ = self.commit(vec![p], &[]);
    }

    fn some(&mut self, room: usize, kind: FurnitureKind, p: f64, max: usize) {
        for _ in 0..max {
            if self.chance(p) {
                let _ = self.kind_against_wall(room, kind);
            }
        }
    }

    fn rug(&mut self, room: usize, p: f64) {
        if self.chance(p) {
            let r = self.build(FurnitureKind::Rug);
            let _ = self.free_standing(room, r, 0.0);
        }
    }

    /// Furnishes `room` after its kind.
    fn furnish_room(&mut self, room: usize) {
        match self.layout.rooms[room].kind {
            RoomKind::LivingRoom => self.living_room(room),
            RoomKind::Kitchen => self.kitchen(room),
            RoomKind::DiningRoom => self.dining_room(room),
            RoomKind::Bedroom => self.bedroom(room),
            RoomKind::Bathroom => self.bathroom(room),
            RoomKind::Study => self.study(room),
            RoomKind::OpenOffice => self.open_office(room),
            RoomKind::MeetingRoom => self.meeting_room(room),
            RoomKind::BreakRoom => self.break_room(room),
            RoomKind::Laundry => self.laundry(room),
            RoomKind::Hallway => self.hallway(room),
        }
    }

    /// A rug, a sofa corner, armchairs, shelves, plants, lamps and small pieces.
    fn living_room(&mut self, room: usize) {
        use FurnitureKind as K;
        self.rug(room, 0.8);
        self.sofa_corner(room);
        self.some(room, K::Armchair, 0.7, 2);
        self.some(room, K::Bookshelf, 0.7, 2);
        self.some(room, K::PottedPlant, 0.8, 3);
        self.some(room, K::Lamp, 0.6, 2);
        self.some(room, K::Dresser, 0.3, 1);
        self.some(room, K::SideTable, 0.6, 2);
        self.some(room, K::Piano, 0.2, 1);
        self.some(room, K::ShoeRack, 0.5, 1);
        if self.chance(0.4) {
            let o = self.build(K::Ottoman);
            let _ = self.free_standing(room, o, 0.3);
        }
        self.some(room, K::Bicycle, 0.3, 1);
        self.some(room, K::TrashCan, 0.3, 1);
    }

    /// A sofa against a wall, mostly with a coffee table in front, and a television stand
    /// against the opposite wall with a television on it.
    fn sofa_corner(&mut self, room: usize) {
        let Some((sofa, side)) = self.kind_against_wall(room, FurnitureKind::Sofa) else {
            return;
        };
        if self.chance(0.85) {
            let t = self.build(FurnitureKind::CoffeeTable);
            let _ = self.in_front(sofa, t, 0.4, 0.0, false);
        }
        let stand = self.build(FurnitureKind::TvStand);
        if let Some((s, _)) = self.against_wall(room, stand, Some(side.opposite())) {
            self.television_on(s, 6);
        }
    }

    /// A television on top of placed stand `stand`: up to `tries` televisions are built until
    /// one is no wider than the stand and fits.
    fn television_on(&mut self, stand: usize, tries: usize) {
        let width = self.placed[stand].furniture.size.x;
        for _ in 0..tries {
            let tv = self.build(FurnitureKind::Television);
            if tv.size.x <= width && self.on_top(stand, tv, 0.0).is_some() {
                break;
            }
        }
    }

    /// A counter run with a stove, often a dining table, a bin, sometimes a washing machine.
    fn kitchen(&mut self, room: usize) {
        use FurnitureKind as K;
        self.kitchen_run(room, true);
        if self.chance(0.6) {
            self.table_with_chairs(room, K::DiningTable, K::Chair, 2);
        }
        self.some(room, K::TrashCan, 0.8, 1);
        self.some(room, K::WashingMachine, 0.2, 1);
        self.some(room, K::PottedPlant, 0.4, 2);
    }

    /// A dining table with up to three chairs a side, a dresser, shelves, plants, a lamp.
    fn dining_room(&mut self, room: usize) {
        use FurnitureKind as K;
        self.rug(room, 0.4);
        self.table_with_chairs(room, K::DiningTable, K::Chair, 3);
        self.some(room, K::Dresser, 0.5, 1);
        self.some(room, K::Bookshelf, 0.4, 1);
        self.some(room, K::PottedPlant, 0.7, 2);
        self.some(room, K::Lamp, 0.4, 1);
    }

    /// A bed with nightstands, a closet or a wardrobe, sometimes a workstation.
    fn bedroom(&mut self, room: usize) {
        use FurnitureKind as K;
        self.rug(room, 0.4);
        self.bed_with_nightstands(room);
        if self.rng.random_bool(0.5) {
            self.some(room, K::Closet, 1.0, 1);
        } else {
            self.some(room, K::Wardrobe, 1.0, 1);
        }
        self.some(room, K::Dresser, 0.6, 1);
        if self.chance(0.3) {
            self.workstation(room);
        }
        self.some(room, K::Bookshelf, 0.3, 1);
        self.some(room, K::Lamp, 0.5, 1);
        self.some(room, K::PottedPlant, 0.4, 1);
        self.some(room, K::LaundryBasket, 0.4, 1);
        self.some(room, K::Ottoman, 0.2, 1);
        self.some(room, K::TrashCan, 0.3, 1);
    }

    /// A bed against a wall with, mostly, a nightstand on either side (backs to the same
    /// wall, flush with the bed's head).
    fn bed_with_nightstands(&mut self, room: usize) {
        let Some((bed, side)) = self.kind_against_wall(room, FurnitureKind::Bed) else {
            return;
        };
        let b = self.placed[bed].clone();
        let q = Quat::from_rotation_z(b.yaw);
        for sx in [-1.0f32, 1.0] {
            if !self.chance(0.8) {
                continue;
            }
            let n = self.build(FurnitureKind::Nightstand);
            let x = sx * (b.furniture.size.x / 2.0 + 0.06 + n.size.x / 2.0);
            let y = -b.furniture.size.y / 2.0 + n.size.y / 2.0;
            let p = Placed {
                furniture: n,
                position: snap(b.position + q * Vec3::new(x, y, 0.0)),
                yaw: side.yaw(),
                room,
            };
            let _ = self.commit(vec![p], &[]);
        }
    }

    /// Mostly a bathtub; a toilet and a washbasin; sometimes a washing machine.
    fn bathroom(&mut self, room: usize) {
        use FurnitureKind as K;
        self.some(room, K::Bathtub, 0.85, 1);
        self.some(room, K::Toilet, 1.0, 1);
        self.some(room, K::Washbasin, 1.0, 1);
        self.some(room, K::WashingMachine, 0.3, 1);
        self.some(room, K::LaundryBasket, 0.4, 1);
        self.some(room, K::TrashCan, 0.5, 1);
    }

    /// A workstation, shelves, filing cabinet, sometimes a bicycle or a piano.
    fn study(&mut self, room: usize) {
        use FurnitureKind as K;
        self.workstation(room);
        self.some(room, K::Bookshelf, 0.8, 1);
        self.some(room, K::FilingCabinet, 0.4, 1);
        self.some(room, K::Bicycle, 0.4, 1);
        self.some(room, K::Armchair, 0.3, 1);
        self.some(room, K::SideTable, 0.3, 1);
        self.some(room, K::Piano, 0.15, 1);
        self.some(room, K::PottedPlant, 0.5, 1);
        self.some(room, K::Lamp, 0.5, 1);
    }

    /// Four to seven workstations along the walls, one to three free-standing ones, filing
    /// cabinets, a whiteboard.
    fn open_office(&mut self, room: usize) {
        use FurnitureKind as K;
        let desks = self.rng.random_range(4..=7);
        for _ in 0..desks {
            self.workstation(room);
        }
        for _ in 0..self.rng.random_range(1..=3) {
            self.island_workstation(room);
        }
        self.some(room, K::FilingCabinet, 0.8, 2);
        self.some(room, K::Whiteboard, 0.6, 1);
        self.some(room, K::Bookshelf, 0.5, 1);
        self.some(room, K::PottedPlant, 0.8, 3);
        self.some(room, K::TrashCan, 0.7, 2);
    }

    /// A conference table with office chairs, a whiteboard, half the time a television.
    fn meeting_room(&mut self, room: usize) {
        use FurnitureKind as K;
        self.table_with_chairs(room, K::ConferenceTable, K::OfficeChair, 3);
        self.some(room, K::Whiteboard, 0.9, 1);
        if self.chance(0.5) {
            let stand = self.build(K::TvStand);
            if let Some((s, _)) = self.against_wall(room, stand, None) {
                self.television_on(s, 1);
            }
        }
        self.some(room, K::PottedPlant, 0.6, 1);
    }

    /// A counter run without a stove, a dining table, sometimes a sofa.
    fn break_room(&mut self, room: usize) {
        use FurnitureKind as K;
        self.kitchen_run(room, false);
        self.table_with_chairs(room, K::DiningTable, K::Chair, 2);
        self.some(room, K::Sofa, 0.5, 1);
        self.some(room, K::TrashCan, 0.9, 1);
        self.some(room, K::PottedPlant, 0.6, 1);
    }

    /// A hallway holds at most a few shallow pieces against one of its long walls (a shoe
    /// rack, a plant, a lamp, a bicycle, a bin), none in front of a door, each leaving at least
    /// [`HALLWAY_PASSAGE_M`] beyond the robot's diameter clear across the hallway (one wall
    /// only, so no two pieces face each other across it).
    fn hallway(&mut self, room: usize) {
        use FurnitureKind as K;
        let interior = self.interior(room);
        let along_x = interior.size().x >= interior.size().y;
        let clear = interior.size().min_element();
        let max_depth = clear - WALL_GAP_M - 2.0 * self.config.robot_radius_m - HALLWAY_PASSAGE_M;
        let sides = if along_x {
            [Side::South, Side::North]
        } else {
            [Side::West, Side::East]
        };
        let side = sides[usize::from(self.rng.random_bool(0.5))];
        for (kind, p) in [
            (K::ShoeRack, 0.6),
            (K::PottedPlant, 0.5),
            (K::Lamp, 0.3),
            (K::Bicycle, 0.5),
            (K::TrashCan, 0.2),
        ] {
            if !self.chance(p) {
                continue;
            }
            let f = self.build(kind);
            if f.size.y > max_depth {
                continue;
            }
            let _ = self.against_wall(room, f, Some(side));
        }
    }

    /// Washing machines and laundry baskets, shelves, a bin, sometimes a bicycle.
    fn laundry(&mut self, room: usize) {
        use FurnitureKind as K;
        self.some(room, K::WashingMachine, 1.0, 2);
        self.some(room, K::LaundryBasket, 0.8, 2);
        self.some(room, K::Bookshelf, 0.5, 1);
        self.some(room, K::TrashCan, 0.6, 1);
        self.some(room, K::Bicycle, 0.3, 1);
    }
}

/// A copy of a wall cabinet narrowed to `width` (keeps the look; scales X only).
fn scaled_width(mut f: Furniture, width: f32) -> Furniture {
    let s = width / f.size.x;
    for m in &mut f.meshes {
        for p in &mut m.positions {
            p.x *= s;
        }
    }
    f.size.x = width;
    f
}

/// Rounds a position to 0.1 mm so files stay short and exact.
fn snap(p: Vec3) -> Vec3 {
    (p * 10_000.0).round() / 10_000.0
}

/// Wraps an angle to `(-pi, pi]`, snapped to the nearest quarter turn.
fn wrap(yaw: f32) -> f32 {
    match ((yaw / FRAC_PI_2).round() as i64).rem_euclid(4) {
        0 => 0.0,
        1 => FRAC_PI_2,
        2 => PI,
        _ => -FRAC_PI_2,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::generate::preset::Preset;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn furnished(preset: Preset, seed: u64) -> (Layout, Vec<Placed>) {
        let config = GeneratorConfig::new(preset, seed);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (size, kinds) = config.preset.program(&mut rng, preset.has_hallway(seed));
        let layout = loop {
            if let Ok(l) = Layout::generate(&mut rng, &config, size, &kinds, 2.4) {
                break l;
            }
        };
        let placed = furnish(&mut rng, &config, &layout);
        (layout, placed)
    }

    #[test]
    fn floor_pieces_do_not_overlap_and_stay_in_their_rooms() {
        for preset in Preset::ALL {
            for seed in 0..10 {
                let (layout, placed) = furnished(preset, seed);
                assert!(
                    placed.len() >= 8,
                    "{preset} {seed}: only {} pieces",
                    placed.len()
                );
                for (i, a) in placed.iter().enumerate() {
                    let interior = layout.rooms[a.room].rect.inflated(-0.05);
                    assert!(
                        interior.contains_rect(&a.footprint()),
                        "{:?} leaves its room",
                        a.furniture.kind
                    );
                    if !a.is_obstacle(1.4) || a.position.z > 0.0 {
                        continue;
                    }
                    for b in placed[i + 1..]
                        .iter()
                        .filter(|b| b.is_obstacle(1.4) && b.position.z == 0.0)
                    {
                        // Touching (a counter run) is fine, overlapping by more than 1 mm is not.
                        let overlap = a.footprint().inflated(-0.001).overlaps(&b.footprint());
                        assert!(
                            !overlap,
                            "{preset} {seed}: {:?} overlaps {:?}",
                            a.furniture.kind, b.furniture.kind
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn yaws_are_quarter_turns_and_backs_face_walls() {
        let (layout, placed) = furnished(Preset::Apartment, 3);
        for p in &placed {
            let k = (p.yaw / FRAC_PI_2).round();
            assert!((p.yaw - k * FRAC_PI_2).abs() < 1e-6);
            if p.furniture.kind == FurnitureKind::Refrigerator {
                // Its back (local -Y) points at the nearest wall of its room.
                let back = Quat::from_rotation_z(p.yaw) * Vec3::NEG_Y;
                let interior = layout.rooms[p.room].rect.inflated(-0.05);
                let fp = p.footprint();
                let gap = if back.x > 0.5 {
                    interior.max.x - fp.max.x
                } else if back.x < -0.5 {
                    fp.min.x - interior.min.x
                } else if back.y > 0.5 {
                    interior.max.y - fp.max.y
                } else {
                    fp.min.y - interior.min.y
                };
                assert!(gap.abs() < 0.03, "refrigerator back {gap} m from the wall");
            }
        }
    }
}
