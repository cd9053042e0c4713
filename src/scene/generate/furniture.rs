//! Recognisable household furniture built from primitives (legs, seats, backs, shelves,
//! doors), with a description naming its colours and materials.
//!
//! Entry points: [`FurnitureKind`] (the classes, with their semantic labels) and
//! [`FurnitureKind::build`].
//!
//! Local frame of every piece: Z-up, origin at the centre of the footprint on the floor, the
//! back towards -Y (the wall it stands against) and the front towards +Y; the footprint spans
//! `x ∈ [-w/2, w/2]`, `y ∈ [-d/2, d/2]` with `(w, d, h) = size`.

use std::f32::consts::{FRAC_PI_2, TAU};

use rand::Rng;

use crate::math::Vec3;
use crate::scene::Mesh;

use super::palette::{self, APPLIANCE, BRIGHT, FABRIC, POT, STONE, WOOD, fixed};
use super::parts::Parts;
use super::primitives::{
    cuboid, cylinder_between, cylinder_z, ellipsoid, frustum_between, rotate_z, torus,
};

/// A furniture class. [`FurnitureKind::label`] is its semantic label.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum FurnitureKind {
    /// A sofa.
    Sofa,
    /// An armchair.
    Armchair,
    /// A coffee table.
    CoffeeTable,
    /// A tv stand.
    TvStand,
    /// A television.
    Television,
    /// A bed.
    Bed,
    /// A nightstand.
    Nightstand,
    /// A wardrobe.
    Wardrobe,
    /// A closet.
    Closet,
    /// A jacket.
    Jacket,
    /// A bookshelf.
    Bookshelf,
    /// A dining table.
    DiningTable,
    /// A chair.
    Chair,
    /// A desk.
    Desk,
    /// An office chair.
    OfficeChair,
    /// A computer.
    Computer,
    /// A refrigerator.
    Refrigerator,
    /// A kitchen counter.
    KitchenCounter,
    /// A sink.
    Sink,
    /// A stove.
    Stove,
    /// A cabinet.
    Cabinet,
    /// A bathtub.
    Bathtub,
    /// A toilet.
    Toilet,
    /// A washbasin.
    Washbasin,
    /// A potted plant.
    PottedPlant,
    /// A lamp.
    Lamp,
    /// A bicycle.
    Bicycle,
    /// A rug.
    Rug,
    /// A dresser.
    Dresser,
    /// A microwave.
    Microwave,
    /// A washing machine.
    WashingMachine,
    /// A trash can.
    TrashCan,
    /// A filing cabinet.
    FilingCabinet,
    /// A whiteboard.
    Whiteboard,
    /// A conference table.
    ConferenceTable,
    /// A side table.
    SideTable,
    /// A shoe rack.
    ShoeRack,
    /// A piano.
    Piano,
    /// An ottoman.
    Ottoman,
    /// A laundry basket.
    LaundryBasket,
}

impl FurnitureKind {
    /// Every class, in label order of declaration.
    pub const ALL: &'static [FurnitureKind] = &[
        Self::Sofa,
        Self::Armchair,
        Self::CoffeeTable,
        Self::TvStand,
        Self::Television,
        Self::Bed,
        Self::Nightstand,
        Self::Wardrobe,
        Self::Closet,
        Self::Jacket,
        Self::Bookshelf,
        Self::DiningTable,
        Self::Chair,
        Self::Desk,
        Self::OfficeChair,
        Self::Computer,
        Self::Refrigerator,
        Self::KitchenCounter,
        Self::Sink,
        Self::Stove,
        Self::Cabinet,
        Self::Bathtub,
        Self::Toilet,
        Self::Washbasin,
        Self::PottedPlant,
        Self::Lamp,
        Self::Bicycle,
        Self::Rug,
        Self::Dresser,
        Self::Microwave,
        Self::WashingMachine,
        Self::TrashCan,
        Self::FilingCabinet,
        Self::Whiteboard,
        Self::ConferenceTable,
        Self::SideTable,
        Self::ShoeRack,
        Self::Piano,
        Self::Ottoman,
        Self::LaundryBasket,
    ];

    /// The semantic label (lower case, words separated by spaces).
    pub fn label(self) -> &'static str {
        match self {
            Self::Sofa => "sofa",
            Self::Armchair => "armchair",
            Self::CoffeeTable => "coffee table",
            Self::TvStand => "tv stand",
            Self::Television => "television",
            Self::Bed => "bed",
            Self::Nightstand => "nightstand",
            Self::Wardrobe => "wardrobe",
            Self::Closet => "closet",
            Self::Jacket => "jacket",
            Self::Bookshelf => "bookshelf",
            Self::DiningTable => "dining table",
            Self::Chair => "chair",
            Self::Desk => "desk",
            Self::OfficeChair => "office chair",
            Self::Computer => "computer",
            Self::Refrigerator => "refrigerator",
            Self::KitchenCounter => "kitchen counter",
            Self::Sink => "sink",
            Self::Stove => "stove",
            Self::Cabinet => "cabinet",
            Self::Bathtub => "bathtub",
            Self::Toilet => "toilet",
            Self::Washbasin => "washbasin",
            Self::PottedPlant => "potted plant",
            Self::Lamp => "lamp",
            Self::Bicycle => "bicycle",
            Self::Rug => "rug",
            Self::Dresser => "dresser",
            Self::Microwave => "microwave",
            Self::WashingMachine => "washing machine",
            Self::TrashCan => "trash can",
            Self::FilingCabinet => "filing cabinet",
            Self::Whiteboard => "whiteboard",
            Self::ConferenceTable => "conference table",
            Self::SideTable => "side table",
            Self::ShoeRack => "shoe rack",
            Self::Piano => "piano",
            Self::Ottoman => "ottoman",
            Self::LaundryBasket => "laundry basket",
        }
    }

    /// Whether the robot can drive over it (a rug), so it is no obstacle.
    pub fn is_traversable(self) -> bool {
        matches!(self, Self::Rug)
    }

    /// Builds one random instance of this class.
    pub fn build<R: Rng>(self, rng: &mut R) -> Furniture {
        match self {
            Self::Sofa => sofa(rng, false),
            Self::Armchair => sofa(rng, true),
            Self::CoffeeTable => table(rng, self),
            Self::TvStand => tv_stand(rng),
            Self::Television => television(rng),
            Self::Bed => bed(rng),
            Self::Nightstand => drawers(rng, self),
            Self::Wardrobe => wardrobe(rng),
            Self::Closet => closet(rng),
            Self::Jacket => jacket(rng, Vec3::new(0.0, 0.0, 1.7)),
            Self::Bookshelf => bookshelf(rng),
            Self::DiningTable | Self::ConferenceTable => table(rng, self),
            Self::Chair => chair(rng),
            Self::Desk => desk(rng),
            Self::OfficeChair => office_chair(rng),
            Self::Computer => computer(rng),
            Self::Refrigerator => refrigerator(rng),
            Self::KitchenCounter => counter(rng, false),
            Self::Sink => counter(rng, true),
            Self::Stove => stove(rng),
            Self::Cabinet => wall_cabinet(rng),
            Self::Bathtub => bathtub(rng),
            Self::Toilet => toilet(rng),
            Self::Washbasin => washbasin(rng),
            Self::PottedPlant => potted_plant(rng),
            Self::Lamp => lamp(rng),
            Self::Bicycle => bicycle(rng),
            Self::Rug => rug(rng),
            Self::Dresser => drawers(rng, self),
            Self::Microwave => microwave(rng),
            Self::WashingMachine => washing_machine(rng),
            Self::TrashCan => trash_can(rng),
            Self::FilingCabinet => drawers(rng, self),
            Self::Whiteboard => whiteboard(rng),
            Self::SideTable => side_table(rng),
            Self::ShoeRack => shoe_rack(rng),
            Self::Piano => piano(rng),
            Self::Ottoman => ottoman(rng),
            Self::LaundryBasket => laundry_basket(rng),
        }
    }
}

/// One generated piece of furniture in its local frame (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct Furniture {
    /// The class.
    pub kind: FurnitureKind,
    /// A description naming colours, materials and parts ("a tall white refrigerator with two
    /// doors").
    pub description: String,
    /// The geometry, one mesh per colour, local frame.
    pub meshes: Vec<Mesh>,
    /// Footprint width (x), depth (y) and height (z), metres.
    pub size: Vec3,
    /// Height of the top surface on which smaller items may stand (metres above the floor).
    pub top_z: f32,
    /// Separate objects that belong to this one (jackets in a closet), in this piece's local
    /// frame.
    pub attachments: Vec<Furniture>,
}

/// A random length in `[lo, hi)`, rounded to whole centimetres.
fn dim<R: Rng>(rng: &mut R, lo: f32, hi: f32) -> f32 {
    (rng.random_range(lo..hi) * 100.0).round() / 100.0
}

fn article(word: &str) -> &'static str {
    match word.chars().next() {
        Some('a' | 'e' | 'i' | 'o' | 'u') => "an",
        _ => "a",
    }
}

fn number_word(n: usize) -> String {
    const WORDS: [&str; 11] = [
        "no", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten",
    ];
    WORDS
        .get(n)
        .map_or_else(|| n.to_string(), |w| (*w).to_string())
}

/// Assembles a piece; `size` is enlarged where the geometry reaches beyond it (handles,
/// knobs), so the footprint always contains the geometry.
fn piece(
    kind: FurnitureKind,
    description: String,
    parts: Parts,
    size: Vec3,
    top_z: f32,
) -> Furniture {
    let meshes = parts.finish();
    let mut size = size;
    for p in meshes.iter().flat_map(|m| &m.positions) {
        size.x = size.x.max(2.0 * p.x.abs());
        size.y = size.y.max(2.0 * p.y.abs());
        size.z = size.z.max(p.z);
    }
    Furniture {
        kind,
        description,
        meshes,
        size,
        top_z,
        attachments: Vec::new(),
    }
}

fn sofa<R: Rng>(rng: &mut R, armchair: bool) -> Furniture {
    let seats = if armchair { 1 } else { rng.random_range(2..=3) };
    let seat_w = dim(rng, 0.55, 0.7);
    let arm = dim(rng, 0.12, 0.2);
    let w = seats as f32 * seat_w + 2.0 * arm;
    let d = dim(rng, 0.8, 0.95);
    let h = dim(rng, 0.75, 0.9);
    let fabric = palette::pick(rng, FABRIC);
    let leather = rng.random_bool(0.3);
    let legs = palette::pick(rng, WOOD);
    let mut p = Parts::default();
    let (base_z, seat_z, back_d) = (0.1, 0.42, 0.2);
    p.legs(w, d, 0.08, 0.025, base_z, legs);
    p.cube(
        [-w / 2.0, -d / 2.0, base_z],
        [w / 2.0, d / 2.0, seat_z - 0.08],
        fabric,
    );
    for i in 0..seats {
        let x0 = -w / 2.0 + arm + i as f32 * seat_w;
        p.cube(
            [x0 + 0.01, -d / 2.0 + back_d, seat_z - 0.08],
            [x0 + seat_w - 0.01, d / 2.0 - 0.02, seat_z],
            fabric,
        );
    }
    p.cube(
        [-w / 2.0, -d / 2.0, seat_z - 0.08],
        [w / 2.0, -d / 2.0 + back_d, h],
        fabric,
    );
    for sx in [-1.0, 1.0] {
        let (x0, x1) = if sx < 0.0 {
            (-w / 2.0, -w / 2.0 + arm)
        } else {
            (w / 2.0 - arm, w / 2.0)
        };
        p.cube(
            [x0, -d / 2.0 + back_d, seat_z - 0.08],
            [x1, d / 2.0, seat_z + 0.2],
            fabric,
        );
    }
    let material = if leather { "leather" } else { "fabric" };
    let description = if armchair {
        format!(
            "{} {} {material} armchair with {} legs",
            article(fabric.name),
            fabric.name,
            legs.name
        )
    } else {
        format!(
            "{} {} {material} {}-seat sofa with {} cushions",
            article(fabric.name),
            fabric.name,
            number_word(seats),
            number_word(seats)
        )
    };
    let kind = if armchair {
        FurnitureKind::Armchair
    } else {
        FurnitureKind::Sofa
    };
    piece(kind, description, p, Vec3::new(w, d, h), seat_z)
}

fn table<R: Rng>(rng: &mut R, kind: FurnitureKind) -> Furniture {
    let (w, d, h) = match kind {
        FurnitureKind::CoffeeTable => (
            dim(rng, 0.9, 1.2),
            dim(rng, 0.5, 0.65),
            dim(rng, 0.38, 0.46),
        ),
        FurnitureKind::ConferenceTable => (dim(rng, 2.0, 2.8), dim(rng, 1.0, 1.2), 0.75),
        _ => (
            dim(rng, 1.3, 1.8),
            dim(rng, 0.8, 0.95),
            dim(rng, 0.73, 0.77),
        ),
    };
    let wood = palette::pick(rng, WOOD);
    let metal_legs = rng.random_bool(0.4);
    let leg_color = if metal_legs { fixed::METAL } else { wood };
    let top = 0.04;
    let mut p = Parts::default();
    p.cube([-w / 2.0, -d / 2.0, h - top], [w / 2.0, d / 2.0, h], wood);
    p.legs(w, d, 0.07, 0.03, h - top, leg_color);
    let shelf = kind == FurnitureKind::CoffeeTable && rng.random_bool(0.5);
    if shelf {
        p.cube(
            [-w / 2.0 + 0.1, -d / 2.0 + 0.1, 0.1],
            [w / 2.0 - 0.1, d / 2.0 - 0.1, 0.12],
            wood,
        );
    }
    let legs = if metal_legs {
        "metal legs"
    } else {
        "four legs"
    };
    let description = match kind {
        FurnitureKind::CoffeeTable => format!(
            "a low {} coffee table with {legs}{}",
            wood.name,
            if shelf { " and a lower shelf" } else { "" }
        ),
        FurnitureKind::ConferenceTable => {
            format!("a long {} conference table with {legs}", wood.name)
        }
        _ => format!("a rectangular {} dining table with {legs}", wood.name),
    };
    piece(kind, description, p, Vec3::new(w, d, h), h)
}

fn tv_stand<R: Rng>(rng: &mut R) -> Furniture {
    let (w, d, h) = (
        dim(rng, 1.2, 1.8),
        dim(rng, 0.38, 0.45),
        dim(rng, 0.45, 0.55),
    );
    let wood = palette::pick(rng, WOOD);
    let mut p = Parts::default();
    p.legs(w, d, 0.05, 0.02, 0.08, fixed::METAL);
    p.cube([-w / 2.0, -d / 2.0, 0.08], [w / 2.0, d / 2.0, h], wood);
    for sx in [-1.0f32, 1.0] {
        let (x0, x1) = if sx < 0.0 {
            (-w / 2.0 + 0.02, -0.01)
        } else {
            (0.01, w / 2.0 - 0.02)
        };
        p.cube([x0, d / 2.0, 0.1], [x1, d / 2.0 + 0.01, h - 0.02], wood);
        p.cube(
            [sx * 0.05 - 0.01, d / 2.0 + 0.01, h - 0.15],
            [sx * 0.05 + 0.01, d / 2.0 + 0.03, h - 0.08],
            fixed::METAL,
        );
    }
    let description = format!("a low {} TV stand with two doors", wood.name);
    piece(
        FurnitureKind::TvStand,
        description,
        p,
        Vec3::new(w, d + 0.06, h),
        h,
    )
}

fn television<R: Rng>(rng: &mut R) -> Furniture {
    let inches = [40usize, 43, 50, 55][rng.random_range(0..4)];
    let diag = inches as f32 * 0.0254;
    let w = (diag * 16.0 / (337.0f32).sqrt() * 100.0).round() / 100.0;
    let sh = (w * 9.0 / 16.0 * 100.0).round() / 100.0;
    let (d, foot_h, neck) = (0.22, 0.02, 0.08);
    let mut p = Parts::default();
    p.cube([-0.2, -d / 2.0, 0.0], [0.2, d / 2.0, foot_h], fixed::DARK);
    p.cube(
        [-0.04, -0.03, foot_h],
        [0.04, 0.0, foot_h + neck],
        fixed::DARK,
    );
    let z0 = foot_h + neck;
    p.cube([-w / 2.0, -0.03, z0], [w / 2.0, 0.02, z0 + sh], fixed::DARK);
    p.cube(
        [-w / 2.0 + 0.01, 0.02, z0 + 0.01],
        [w / 2.0 - 0.01, 0.025, z0 + sh - 0.01],
        fixed::SCREEN,
    );
    let description = format!("a black {inches}-inch flat-screen television on a stand foot");
    piece(
        FurnitureKind::Television,
        description,
        p,
        Vec3::new(w, d, z0 + sh),
        z0 + sh,
    )
}

fn bed<R: Rng>(rng: &mut R) -> Furniture {
    let double = rng.random_bool(0.65);
    let w = if double {
        dim(rng, 1.4, 1.8)
    } else {
        dim(rng, 0.9, 1.0)
    };
    let d = dim(rng, 2.0, 2.15);
    let wood = palette::pick(rng, WOOD);
    let blanket = palette::pick(rng, FABRIC);
    let head_h = dim(rng, 0.9, 1.1);
    let (frame_z, mattress_z) = (0.35, 0.55);
    let mut p = Parts::default();
    p.legs(w, d, 0.05, 0.03, 0.12, wood);
    p.cube(
        [-w / 2.0, -d / 2.0 + 0.06, 0.12],
        [w / 2.0, d / 2.0, frame_z],
        wood,
    );
    p.cube(
        [-w / 2.0, -d / 2.0, 0.0],
        [w / 2.0, -d / 2.0 + 0.06, head_h],
        wood,
    );
    p.cube(
        [-w / 2.0 + 0.02, -d / 2.0 + 0.06, frame_z],
        [w / 2.0 - 0.02, d / 2.0 - 0.02, mattress_z],
        fixed::LINEN,
    );
    let split = -d / 2.0 + 0.06 + 0.55;
    p.cube(
        [-w / 2.0 + 0.01, split, mattress_z - 0.1],
        [w / 2.0 - 0.01, d / 2.0 - 0.01, mattress_z + 0.03],
        blanket,
    );
    let pillows = if double { 2 } else { 1 };
    for i in 0..pillows {
        let cx = if pillows == 1 {
            0.0
        } else {
            (i as f32 - 0.5) * w / 2.0
        };
        let pw = (w / pillows as f32 - 0.15).min(0.6);
        p.add(
            ellipsoid(
                Vec3::new(cx, -d / 2.0 + 0.3, mattress_z + 0.05),
                Vec3::new(pw / 2.0, 0.18, 0.06),
                10,
                5,
            ),
            fixed::LINEN,
        );
    }
    let description = format!(
        "a {} bed with a {} blanket, {} pillow{} and a {} headboard",
        if double { "double" } else { "single" },
        blanket.name,
        number_word(pillows),
        if pillows == 1 { "" } else { "s" },
        wood.name
    );
    piece(
        FurnitureKind::Bed,
        description,
        p,
        Vec3::new(w, d, head_h),
        mattress_z,
    )
}

/// Nightstands, dressers and filing cabinets: a body with a grid of drawers.
fn drawers<R: Rng>(rng: &mut R, kind: FurnitureKind) -> Furniture {
    let (w, d, h, rows, cols, color) = match kind {
        FurnitureKind::Nightstand => (
            dim(rng, 0.4, 0.5),
            dim(rng, 0.35, 0.42),
            dim(rng, 0.5, 0.6),
            2,
            1,
            palette::pick(rng, WOOD),
        ),
        FurnitureKind::FilingCabinet => (
            0.47,
            0.6,
            dim(rng, 1.0, 1.35),
            rng.random_range(3..=4),
            1,
            palette::pick(rng, &APPLIANCE[..2]),
        ),
        _ => (
            dim(rng, 0.9, 1.3),
            dim(rng, 0.45, 0.52),
            dim(rng, 0.75, 0.95),
            3,
            2,
            palette::pick(rng, WOOD),
        ),
    };
    let mut p = Parts::default();
    let foot = 0.06;
    p.cube(
        [-w / 2.0, -d / 2.0, foot],
        [w / 2.0, d / 2.0 - 0.02, h],
        color,
    );
    p.cube(
        [-w / 2.0 + 0.03, -d / 2.0 + 0.03, 0.0],
        [w / 2.0 - 0.03, d / 2.0 - 0.05, foot],
        fixed::DARK,
    );
    let (dw, dh) = ((w - 0.02) / cols as f32, (h - foot - 0.02) / rows as f32);
    for r in 0..rows {
        for col in 0..cols {
            let x0 = -w / 2.0 + 0.01 + col as f32 * dw;
            let z0 = foot + 0.01 + r as f32 * dh;
            p.cube(
                [x0 + 0.01, d / 2.0 - 0.02, z0 + 0.01],
                [x0 + dw - 0.01, d / 2.0, z0 + dh - 0.01],
                color,
            );
            let cx = x0 + dw / 2.0;
            p.cube(
                [cx - 0.05, d / 2.0, z0 + dh / 2.0],
                [cx + 0.05, d / 2.0 + 0.02, z0 + dh / 2.0 + 0.02],
                fixed::METAL,
            );
        }
    }
    let n = rows * cols;
    let description = match kind {
        FurnitureKind::Nightstand => format!(
            "a small {} nightstand with {} drawers",
            color.name,
            number_word(n)
        ),
        FurnitureKind::FilingCabinet => format!(
            "a {} metal filing cabinet with {} drawers",
            color.name,
            number_word(n)
        ),
        _ => format!(
            "{} {} dresser with {} drawers",
            article(color.name),
            color.name,
            number_word(n)
        ),
    };
    piece(kind, description, p, Vec3::new(w, d + 0.02, h), h)
}

fn wardrobe<R: Rng>(rng: &mut R) -> Furniture {
    let doors = rng.random_range(2..=3);
    let w = doors as f32 * dim(rng, 0.45, 0.55);
    let (d, h) = (dim(rng, 0.55, 0.62), dim(rng, 1.9, 2.2));
    let color = palette::pick(rng, WOOD);
    let mut p = Parts::default();
    p.cube(
        [-w / 2.0, -d / 2.0, 0.0],
        [w / 2.0, d / 2.0 - 0.02, h],
        color,
    );
    let dw = w / doors as f32;
    for i in 0..doors {
        let x0 = -w / 2.0 + i as f32 * dw;
        p.cube(
            [x0 + 0.005, d / 2.0 - 0.02, 0.05],
            [x0 + dw - 0.005, d / 2.0, h - 0.03],
            color,
        );
        let hx = if i % 2 == 0 {
            x0 + dw - 0.06
        } else {
            x0 + 0.06
        };
        p.cube(
            [hx - 0.01, d / 2.0, h / 2.0 - 0.2],
            [hx + 0.01, d / 2.0 + 0.025, h / 2.0 + 0.2],
            fixed::METAL,
        );
    }
    let description = format!(
        "a tall {} wardrobe with {} doors",
        color.name,
        number_word(doors)
    );
    piece(
        FurnitureKind::Wardrobe,
        description,
        p,
        Vec3::new(w, d + 0.05, h),
        h,
    )
}

fn jacket<R: Rng>(rng: &mut R, hook: Vec3) -> Furniture {
    let color = palette::pick(rng, &[FABRIC, BRIGHT].concat());
    let long = rng.random_bool(0.4);
    let len = if long { 0.95 } else { 0.7 };
    let (half_w, half_t) = (0.24, 0.06);
    let mut p = Parts::default();
    // Hanger hook and bar, then torso and sleeves; width across Y (the rail runs along X).
    p.add(
        cylinder_z(hook - Vec3::new(0.0, 0.0, 0.08), 0.006, 0.08, 6),
        fixed::METAL,
    );
    let top = hook.z - 0.08;
    p.cube(
        [hook.x - 0.01, hook.y - 0.21, top - 0.02],
        [hook.x + 0.01, hook.y + 0.21, top],
        fixed::METAL,
    );
    p.cube(
        [hook.x - half_t, hook.y - half_w, top - len],
        [hook.x + half_t, hook.y + half_w, top - 0.02],
        color,
    );
    for s in [-1.0, 1.0] {
        let y = hook.y + s * (half_w + 0.04);
        p.cube(
            [hook.x - 0.04, y - 0.04, top - 0.62],
            [hook.x + 0.04, y + 0.04, top - 0.04],
            color,
        );
    }
    let description = format!(
        "{} {} {} hanging on a hanger",
        article(color.name),
        color.name,
        if long {
            "long coat-like jacket"
        } else {
            "jacket"
        }
    );
    let size = Vec3::new(2.0 * half_t, 2.0 * (half_w + 0.08), hook.z);
    piece(FurnitureKind::Jacket, description, p, size, hook.z)
}

fn closet<R: Rng>(rng: &mut R) -> Furniture {
    let (w, d, h) = (dim(rng, 1.0, 1.5), 0.6, dim(rng, 1.9, 2.1));
    let color = palette::pick(rng, WOOD);
    let t = 0.03;
    let mut p = Parts::default();
    p.cube([-w / 2.0, -d / 2.0, 0.0], [-w / 2.0 + t, d / 2.0, h], color);
    p.cube([w / 2.0 - t, -d / 2.0, 0.0], [w / 2.0, d / 2.0, h], color);
    p.cube([-w / 2.0, -d / 2.0, h - t], [w / 2.0, d / 2.0, h], color);
    p.cube(
        [-w / 2.0 + t, -d / 2.0, 0.0],
        [w / 2.0 - t, d / 2.0, 0.12],
        color,
    );
    p.cube(
        [-w / 2.0 + t, -d / 2.0, 0.0],
        [w / 2.0 - t, -d / 2.0 + 0.015, h - t],
        color,
    );
    p.cube(
        [-w / 2.0 + t, -d / 2.0 + 0.015, h - 0.33],
        [w / 2.0 - t, d / 2.0, h - 0.3],
        color,
    );
    let rail_z = h - 0.42;
    p.add(
        cylinder_between(
            Vec3::new(-w / 2.0 + t, 0.0, rail_z),
            Vec3::new(w / 2.0 - t, 0.0, rail_z),
            0.012,
            8,
        ),
        fixed::METAL,
    );
    let n = rng.random_range(2..=((w / 0.2) as usize).clamp(2, 6));
    let spacing = (w - 2.0 * t) / (n as f32 + 1.0);
    let attachments: Vec<Furniture> = (0..n)
        .map(|i| {
            let x = -w / 2.0 + t + spacing * (i as f32 + 1.0);
            jacket(rng, Vec3::new(x, 0.0, rail_z + 0.08))
        })
        .collect();
    let description = format!(
        "an open {} closet with a hanging rail, a top shelf and {} jackets",
        color.name,
        number_word(n)
    );
    let mut f = piece(FurnitureKind::Closet, description, p, Vec3::new(w, d, h), h);
    f.attachments = attachments;
    f
}

fn bookshelf<R: Rng>(rng: &mut R) -> Furniture {
    let (w, d, h) = (dim(rng, 0.8, 1.2), dim(rng, 0.3, 0.36), dim(rng, 1.6, 2.0));
    let shelves = rng.random_range(4..=5);
    let wood = palette::pick(rng, WOOD);
    let t = 0.025;
    let mut p = Parts::default();
    p.cube([-w / 2.0, -d / 2.0, 0.0], [-w / 2.0 + t, d / 2.0, h], wood);
    p.cube([w / 2.0 - t, -d / 2.0, 0.0], [w / 2.0, d / 2.0, h], wood);
    p.cube(
        [-w / 2.0 + t, -d / 2.0, 0.0],
        [w / 2.0 - t, -d / 2.0 + 0.01, h],
        wood,
    );
    let gap = (h - t) / shelves as f32;
    let mut books = 0;
    for s in 0..=shelves {
        let z = s as f32 * gap;
        p.cube(
            [-w / 2.0 + t, -d / 2.0 + 0.01, z],
            [w / 2.0 - t, d / 2.0, z + t],
            wood,
        );
        if s == shelves {
            break;
        }
        let mut x = -w / 2.0 + t + 0.01;
        while x < w / 2.0 - t - 0.1 {
            let bw = dim(rng, 0.025, 0.06);
            if rng.random_bool(0.2) {
                x += bw + 0.02;
                continue;
            }
            let bh = (gap - t - 0.03).min(dim(rng, 0.18, 0.3));
            let bd = dim(rng, 0.15, d - 0.04);
            let color = palette::pick(rng, BRIGHT);
            p.cube(
                [x, -d / 2.0 + 0.012, z + t],
                [x + bw, -d / 2.0 + 0.012 + bd, z + t + bh],
                color,
            );
            x += bw + 0.003;
            books += 1;
        }
    }
    let description = format!(
        "{} {} bookshelf with {} shelves holding {} colourful books",
        article(wood.name),
        wood.name,
        number_word(shelves),
        books
    );
    piece(
        FurnitureKind::Bookshelf,
        description,
        p,
        Vec3::new(w, d, h),
        h,
    )
}

fn chair<R: Rng>(rng: &mut R) -> Furniture {
    let (w, d) = (dim(rng, 0.42, 0.5), dim(rng, 0.45, 0.52));
    let (seat_z, back_h) = (dim(rng, 0.44, 0.47), dim(rng, 0.85, 0.95));
    let wood = palette::pick(rng, WOOD);
    let seat = palette::pick(rng, FABRIC);
    let mut p = Parts::default();
    p.legs(w, d, 0.03, 0.018, seat_z - 0.04, wood);
    p.cube(
        [-w / 2.0, -d / 2.0, seat_z - 0.04],
        [w / 2.0, d / 2.0, seat_z - 0.01],
        wood,
    );
    p.cube(
        [-w / 2.0 + 0.02, -d / 2.0 + 0.02, seat_z - 0.01],
        [w / 2.0 - 0.02, d / 2.0 - 0.02, seat_z + 0.02],
        seat,
    );
    for sx in [-1.0, 1.0] {
        let x = sx * (w / 2.0 - 0.03);
        p.cube(
            [x - 0.018, -d / 2.0, seat_z],
            [x + 0.018, -d / 2.0 + 0.035, back_h],
            wood,
        );
    }
    p.cube(
        [-w / 2.0 + 0.03, -d / 2.0, back_h - 0.2],
        [w / 2.0 - 0.03, -d / 2.0 + 0.025, back_h - 0.02],
        wood,
    );
    let description = format!(
        "{} {} chair with {} {} seat cushion",
        article(wood.name),
        wood.name,
        article(seat.name),
        seat.name
    );
    piece(
        FurnitureKind::Chair,
        description,
        p,
        Vec3::new(w, d, back_h),
        seat_z,
    )
}

fn desk<R: Rng>(rng: &mut R) -> Furniture {
    let (w, d, h) = (
        dim(rng, 1.2, 1.6),
        dim(rng, 0.6, 0.75),
        dim(rng, 0.72, 0.76),
    );
    let top = palette::pick(rng, WOOD);
    let frame = palette::pick(rng, APPLIANCE);
    let mut p = Parts::default();
    p.cube([-w / 2.0, -d / 2.0, h - 0.03], [w / 2.0, d / 2.0, h], top);
    // Left: a drawer unit; right: two legs.
    let uw = 0.4;
    p.cube(
        [-w / 2.0 + 0.02, -d / 2.0 + 0.02, 0.0],
        [-w / 2.0 + uw, d / 2.0 - 0.04, h - 0.03],
        frame,
    );
    for k in 0..3 {
        let z0 = 0.03 + k as f32 * (h - 0.09) / 3.0;
        let z1 = z0 + (h - 0.09) / 3.0 - 0.01;
        p.cube(
            [-w / 2.0 + 0.03, d / 2.0 - 0.04, z0],
            [-w / 2.0 + uw - 0.01, d / 2.0 - 0.02, z1],
            frame,
        );
        let cz = (z0 + z1) / 2.0;
        let cx = -w / 2.0 + uw / 2.0;
        p.cube(
            [cx - 0.05, d / 2.0 - 0.02, cz],
            [cx + 0.05, d / 2.0 - 0.005, cz + 0.015],
            fixed::METAL,
        );
    }
    for sy in [-1.0, 1.0] {
        p.add(
            cylinder_z(
                Vec3::new(w / 2.0 - 0.05, sy * (d / 2.0 - 0.05), 0.0),
                0.025,
                h - 0.03,
                8,
            ),
            fixed::METAL,
        );
    }
    let description = format!(
        "{} {} desk with {} {} three-drawer unit",
        article(top.name),
        top.name,
        article(frame.name),
        frame.name
    );
    piece(FurnitureKind::Desk, description, p, Vec3::new(w, d, h), h)
}

fn office_chair<R: Rng>(rng: &mut R) -> Furniture {
    let color = palette::pick(rng, &[fixed::DARK, FABRIC[0], FABRIC[2], FABRIC[7]]);
    let seat_z = dim(rng, 0.45, 0.52);
    let back_top = seat_z + dim(rng, 0.5, 0.65);
    let r = 0.32;
    let mut p = Parts::default();
    for k in 0..5 {
        let yaw = TAU * k as f32 / 5.0;
        let mut leg = cuboid(Vec3::new(0.0, -0.02, 0.06), Vec3::new(r - 0.03, 0.02, 0.1));
        rotate_z(&mut leg, Vec3::ZERO, yaw);
        p.add(leg, fixed::DARK);
        let caster = Vec3::new((r - 0.04) * yaw.cos(), (r - 0.04) * yaw.sin(), 0.0);
        p.add(cylinder_z(caster, 0.03, 0.06, 8), fixed::DARK);
    }
    p.add(
        cylinder_z(Vec3::new(0.0, 0.0, 0.08), 0.03, seat_z - 0.15, 10),
        fixed::METAL,
    );
    p.cube([-0.25, -0.24, seat_z - 0.08], [0.25, 0.25, seat_z], color);
    p.cube(
        [-0.03, -0.26, seat_z - 0.05],
        [0.03, -0.22, seat_z + 0.15],
        fixed::DARK,
    );
    p.cube([-0.23, -0.3, seat_z + 0.1], [0.23, -0.24, back_top], color);
    let arms = rng.random_bool(0.6);
    if arms {
        for sx in [-1.0, 1.0] {
            let x = sx * 0.26;
            p.cube(
                [x - 0.02, -0.05, seat_z],
                [x + 0.02, -0.01, seat_z + 0.2],
                fixed::DARK,
            );
            p.cube(
                [x - 0.03, -0.2, seat_z + 0.2],
                [x + 0.03, 0.15, seat_z + 0.23],
                fixed::DARK,
            );
        }
    }
    let description = format!(
        "{} {} swivel office chair on five casters{}",
        article(color.name),
        color.name,
        if arms { " with armrests" } else { "" }
    );
    piece(
        FurnitureKind::OfficeChair,
        description,
        p,
        Vec3::new(2.0 * r, 2.0 * r, back_top),
        seat_z,
    )
}

fn computer<R: Rng>(rng: &mut R) -> Furniture {
    let inches = [22usize, 24, 27][rng.random_range(0..3)];
    let sw = (inches as f32 * 0.0254 * 16.0 / (337.0f32).sqrt() * 100.0).round() / 100.0;
    let sh = (sw * 9.0 / 16.0 * 100.0).round() / 100.0;
    let body = palette::pick(rng, &[fixed::DARK, APPLIANCE[1], APPLIANCE[0]]);
    let mut p = Parts::default();
    p.cube([-0.12, -0.2, 0.0], [0.12, -0.04, 0.015], body);
    p.cube([-0.03, -0.16, 0.015], [0.03, -0.13, 0.12], body);
    p.cube([-sw / 2.0, -0.15, 0.1], [sw / 2.0, -0.12, 0.1 + sh], body);
    p.cube(
        [-sw / 2.0 + 0.01, -0.12, 0.11],
        [sw / 2.0 - 0.01, -0.115, 0.09 + sh],
        fixed::SCREEN,
    );
    p.cube([-0.22, 0.02, 0.0], [0.22, 0.17, 0.02], body);
    p.cube([0.27, 0.06, 0.0], [0.33, 0.16, 0.03], body);
    let description = format!(
        "a computer with {} {} {inches}-inch monitor, a keyboard and a mouse",
        article(body.name),
        body.name
    );
    let w = sw.max(0.66) + 0.01;
    piece(
        FurnitureKind::Computer,
        description,
        p,
        Vec3::new(w, 0.4, 0.1 + sh),
        0.1 + sh,
    )
}

fn refrigerator<R: Rng>(rng: &mut R) -> Furniture {
    let (w, d, h) = (dim(rng, 0.6, 0.8), dim(rng, 0.62, 0.7), dim(rng, 1.7, 1.95));
    let color = palette::pick(rng, APPLIANCE);
    let mut p = Parts::default();
    p.cube(
        [-w / 2.0, -d / 2.0, 0.0],
        [w / 2.0, d / 2.0 - 0.04, h],
        color,
    );
    let freezer_z = h * dim(rng, 0.3, 0.38);
    for (z0, z1) in [(0.02, freezer_z - 0.01), (freezer_z + 0.01, h - 0.02)] {
        p.cube(
            [-w / 2.0 + 0.01, d / 2.0 - 0.04, z0],
            [w / 2.0 - 0.01, d / 2.0, z1],
            color,
        );
        let hz = if z0 < 0.1 { z1 - 0.25 } else { z0 + 0.1 };
        p.cube(
            [w / 2.0 - 0.07, d / 2.0, hz],
            [w / 2.0 - 0.05, d / 2.0 + 0.04, hz + 0.22],
            fixed::METAL,
        );
    }
    let description = format!(
        "a tall {} refrigerator with two doors, the freezer at the bottom",
        color.name
    );
    piece(
        FurnitureKind::Refrigerator,
        description,
        p,
        Vec3::new(w, d + 0.08, h),
        h,
    )
}

/// Kitchen counter base unit (0.6 m deep, 0.9 m high); with a sink basin and tap when `sink`.
fn counter<R: Rng>(rng: &mut R, sink: bool) -> Furniture {
    let w = if sink {
        dim(rng, 0.8, 1.0)
    } else {
        dim(rng, 0.6, 1.2)
    };
    let (d, h) = (0.62, 0.9);
    let body = palette::pick(rng, WOOD);
    let stone = palette::pick(rng, STONE);
    let top = 0.04;
    let mut p = Parts::default();
    p.cube(
        [-w / 2.0 + 0.02, -d / 2.0, 0.0],
        [w / 2.0 - 0.02, d / 2.0 - 0.07, 0.1],
        fixed::DARK,
    );
    p.cube(
        [-w / 2.0, -d / 2.0, 0.1],
        [w / 2.0, d / 2.0 - 0.04, h - top],
        body,
    );
    let doors = if w > 0.7 { 2 } else { 1 };
    let dw = w / doors as f32;
    for i in 0..doors {
        let x0 = -w / 2.0 + i as f32 * dw;
        p.cube(
            [x0 + 0.005, d / 2.0 - 0.04, 0.11],
            [x0 + dw - 0.005, d / 2.0 - 0.02, h - top - 0.01],
            body,
        );
        let hx = if i == 0 && doors == 2 {
            x0 + dw - 0.05
        } else {
            x0 + 0.05
        };
        p.cube(
            [hx - 0.01, d / 2.0 - 0.02, h - 0.2],
            [hx + 0.01, d / 2.0, h - 0.1],
            fixed::METAL,
        );
    }
    if sink {
        // Countertop around a basin opening, the basin below it and a tap behind it.
        let (bx, by0, by1) = (0.25f32.min(w / 2.0 - 0.1), -d / 2.0 + 0.12, d / 2.0 - 0.08);
        p.cube([-w / 2.0, -d / 2.0, h - top], [-bx, d / 2.0, h], stone);
        p.cube([bx, -d / 2.0, h - top], [w / 2.0, d / 2.0, h], stone);
        p.cube([-bx, -d / 2.0, h - top], [bx, by0, h], stone);
        p.cube([-bx, by1, h - top], [bx, d / 2.0, h], stone);
        let depth = 0.2;
        let z0 = h - top - depth;
        p.cube([-bx, by0, z0], [bx, by1, z0 + 0.01], fixed::METAL);
        p.cube([-bx, by0, z0], [-bx + 0.01, by1, h - top], fixed::METAL);
        p.cube([bx - 0.01, by0, z0], [bx, by1, h - top], fixed::METAL);
        p.cube([-bx, by0, z0], [bx, by0 + 0.01, h - top], fixed::METAL);
        p.cube([-bx, by1 - 0.01, z0], [bx, by1, h - top], fixed::METAL);
        let tap = Vec3::new(0.0, -d / 2.0 + 0.06, h);
        p.add(cylinder_z(tap, 0.018, 0.3, 10), fixed::METAL);
        p.add(
            cylinder_between(
                tap + Vec3::new(0.0, 0.0, 0.3),
                tap + Vec3::new(0.0, 0.18, 0.3),
                0.014,
                10,
            ),
            fixed::METAL,
        );
        p.add(
            cylinder_between(
                tap + Vec3::new(0.0, 0.18, 0.3),
                tap + Vec3::new(0.0, 0.18, 0.24),
                0.014,
                10,
            ),
            fixed::METAL,
        );
        let description = format!(
            "a stainless steel kitchen sink with a tall tap, set in a {} countertop on a {} cabinet",
            stone.name, body.name
        );
        return piece(
            FurnitureKind::Sink,
            description,
            p,
            Vec3::new(w, d, h + 0.32),
            h,
        );
    }
    p.cube([-w / 2.0, -d / 2.0, h - top], [w / 2.0, d / 2.0, h], stone);
    let description = format!(
        "{} {} kitchen counter with {} door{} and {} {} countertop",
        article(body.name),
        body.name,
        number_word(doors),
        if doors == 1 { "" } else { "s" },
        article(stone.name),
        stone.name
    );
    piece(
        FurnitureKind::KitchenCounter,
        description,
        p,
        Vec3::new(w, d, h),
        h,
    )
}

fn stove<R: Rng>(rng: &mut R) -> Furniture {
    let (w, d, h) = (0.6, 0.62, 0.9);
    let color = palette::pick(rng, APPLIANCE);
    let mut p = Parts::default();
    p.cube(
        [-w / 2.0, -d / 2.0, 0.0],
        [w / 2.0, d / 2.0 - 0.03, h - 0.02],
        color,
    );
    p.cube(
        [-w / 2.0, -d / 2.0, h - 0.02],
        [w / 2.0, d / 2.0 - 0.03, h],
        fixed::DARK,
    );
    p.cube(
        [-w / 2.0 + 0.03, d / 2.0 - 0.03, 0.1],
        [w / 2.0 - 0.03, d / 2.0, 0.7],
        color,
    );
    p.cube(
        [-w / 2.0 + 0.1, d / 2.0, 0.25],
        [w / 2.0 - 0.1, d / 2.0 + 0.005, 0.55],
        fixed::SCREEN,
    );
    p.add(
        cylinder_between(
            Vec3::new(-w / 2.0 + 0.06, d / 2.0 + 0.03, 0.64),
            Vec3::new(w / 2.0 - 0.06, d / 2.0 + 0.03, 0.64),
            0.012,
            8,
        ),
        fixed::METAL,
    );
    for (sx, sy) in [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)] {
        let c = Vec3::new(sx * 0.14, sy * 0.13 - 0.02, h);
        p.add(
            cylinder_z(c, if sy < 0.0 { 0.1 } else { 0.075 }, 0.01, 16),
            fixed::DARK,
        );
        p.add(
            cylinder_z(c + Vec3::new(0.0, 0.0, 0.01), 0.03, 0.005, 12),
            fixed::METAL,
        );
    }
    for k in 0..4 {
        let x = -0.18 + k as f32 * 0.12;
        p.add(
            cylinder_between(
                Vec3::new(x, d / 2.0, 0.8),
                Vec3::new(x, d / 2.0 + 0.03, 0.8),
                0.02,
                10,
            ),
            fixed::DARK,
        );
    }
    let description = format!(
        "{} {} stove with four burners and an oven below",
        article(color.name),
        color.name
    );
    piece(
        FurnitureKind::Stove,
        description,
        p,
        Vec3::new(w, d + 0.09, h + 0.015),
        h,
    )
}

fn wall_cabinet<R: Rng>(rng: &mut R) -> Furniture {
    let (w, d) = (dim(rng, 0.6, 1.2), 0.35);
    let (z0, z1) = (1.45, dim(rng, 2.0, 2.2));
    let color = palette::pick(rng, WOOD);
    let mut p = Parts::default();
    p.cube(
        [-w / 2.0, -d / 2.0, z0],
        [w / 2.0, d / 2.0 - 0.02, z1],
        color,
    );
    let doors = if w > 0.7 { 2 } else { 1 };
    let dw = w / doors as f32;
    for i in 0..doors {
        let x0 = -w / 2.0 + i as f32 * dw;
        p.cube(
            [x0 + 0.005, d / 2.0 - 0.02, z0 + 0.01],
            [x0 + dw - 0.005, d / 2.0, z1 - 0.01],
            color,
        );
        let hx = if i == 0 && doors == 2 {
            x0 + dw - 0.05
        } else {
            x0 + 0.05
        };
        p.cube(
            [hx - 0.01, d / 2.0, z0 + 0.05],
            [hx + 0.01, d / 2.0 + 0.02, z0 + 0.15],
            fixed::METAL,
        );
    }
    let description = format!(
        "{} {} wall-mounted kitchen cabinet with {} door{}",
        article(color.name),
        color.name,
        number_word(doors),
        if doors == 1 { "" } else { "s" }
    );
    piece(
        FurnitureKind::Cabinet,
        description,
        p,
        Vec3::new(w, d + 0.02, z1),
        z1,
    )
}

fn bathtub<R: Rng>(rng: &mut R) -> Furniture {
    let (w, d, h) = (dim(rng, 1.5, 1.75), dim(rng, 0.7, 0.8), dim(rng, 0.5, 0.6));
    let t = 0.07;
    let mut p = Parts::default();
    let shell = fixed::CERAMIC;
    p.cube([-w / 2.0, -d / 2.0, 0.0], [w / 2.0, d / 2.0, 0.12], shell);
    p.cube(
        [-w / 2.0, -d / 2.0, 0.12],
        [-w / 2.0 + t, d / 2.0, h],
        shell,
    );
    p.cube([w / 2.0 - t, -d / 2.0, 0.12], [w / 2.0, d / 2.0, h], shell);
    p.cube(
        [-w / 2.0 + t, -d / 2.0, 0.12],
        [w / 2.0 - t, -d / 2.0 + t, h],
        shell,
    );
    p.cube(
        [-w / 2.0 + t, d / 2.0 - t, 0.12],
        [w / 2.0 - t, d / 2.0, h],
        shell,
    );
    let tap = Vec3::new(w / 2.0 - 0.03, 0.0, h);
    p.add(cylinder_z(tap, 0.015, 0.12, 10), fixed::METAL);
    p.add(
        cylinder_between(
            tap + Vec3::new(0.0, 0.0, 0.12),
            tap + Vec3::new(-0.12, 0.0, 0.12),
            0.012,
            10,
        ),
        fixed::METAL,
    );
    let description = "a white bathtub with a chrome tap".to_string();
    piece(
        FurnitureKind::Bathtub,
        description,
        p,
        Vec3::new(w, d, h + 0.14),
        h,
    )
}

fn toilet<R: Rng>(rng: &mut R) -> Furniture {
    let seat = palette::pick(rng, &[fixed::CERAMIC, fixed::DARK, WOOD[0]]);
    let (w, d) = (0.4, 0.68);
    let mut p = Parts::default();
    let bowl_c = Vec3::new(0.0, d / 2.0 - 0.24, 0.0);
    p.add(
        frustum_between(bowl_c, bowl_c + Vec3::new(0.0, 0.0, 0.28), 0.13, 0.17, 16),
        fixed::CERAMIC,
    );
    p.add(
        ellipsoid(
            bowl_c + Vec3::new(0.0, 0.0, 0.32),
            Vec3::new(0.19, 0.23, 0.08),
            16,
            6,
        ),
        fixed::CERAMIC,
    );
    p.add(
        cylinder_z(bowl_c + Vec3::new(0.0, 0.0, 0.39), 0.18, 0.02, 16),
        seat,
    );
    p.cube(
        [-0.19, -d / 2.0, 0.3],
        [0.19, -d / 2.0 + 0.18, 0.78],
        fixed::CERAMIC,
    );
    p.cube(
        [-0.2, -d / 2.0, 0.78],
        [0.2, -d / 2.0 + 0.19, 0.8],
        fixed::CERAMIC,
    );
    p.cube(
        [0.1, -d / 2.0 + 0.07, 0.8],
        [0.15, -d / 2.0 + 0.11, 0.81],
        fixed::METAL,
    );
    p.cube(
        [-0.05, -d / 2.0 + 0.18, 0.25],
        [0.05, bowl_c.y - 0.1, 0.4],
        fixed::CERAMIC,
    );
    let description = format!(
        "a white ceramic toilet with {} {} seat and a cistern",
        article(seat.name),
        seat.name
    );
    piece(
        FurnitureKind::Toilet,
        description,
        p,
        Vec3::new(w, d, 0.81),
        0.41,
    )
}

fn washbasin<R: Rng>(rng: &mut R) -> Furniture {
    let (w, d, h) = (dim(rng, 0.55, 0.8), 0.46, 0.85);
    let vanity = palette::pick(rng, WOOD);
    let mut p = Parts::default();
    p.cube(
        [-w / 2.0, -d / 2.0, 0.15],
        [w / 2.0, d / 2.0, h - 0.05],
        vanity,
    );
    p.cube(
        [-w / 2.0 + 0.01, d / 2.0, 0.17],
        [w / 2.0 - 0.01, d / 2.0 + 0.015, h - 0.07],
        vanity,
    );
    p.cube(
        [-0.06, d / 2.0 + 0.015, h - 0.14],
        [0.06, d / 2.0 + 0.03, h - 0.12],
        fixed::METAL,
    );
    p.cube(
        [-w / 2.0, -d / 2.0, h - 0.05],
        [w / 2.0, d / 2.0, h],
        fixed::CERAMIC,
    );
    p.add(
        ellipsoid(
            Vec3::new(0.0, 0.03, h),
            Vec3::new(w / 2.0 - 0.08, 0.17, 0.05),
            16,
            6,
        ),
        fixed::CERAMIC,
    );
    let tap = Vec3::new(0.0, -d / 2.0 + 0.05, h);
    p.add(cylinder_z(tap, 0.015, 0.15, 10), fixed::METAL);
    p.add(
        cylinder_between(
            tap + Vec3::new(0.0, 0.0, 0.15),
            tap + Vec3::new(0.0, 0.1, 0.15),
            0.012,
            10,
        ),
        fixed::METAL,
    );
    let mw = (w - 0.1).max(0.45);
    p.cube(
        [-mw / 2.0, -d / 2.0, 1.1],
        [mw / 2.0, -d / 2.0 + 0.02, 1.75],
        fixed::MIRROR,
    );
    let description = format!(
        "a white washbasin on {} {} vanity cabinet with a mirror above it",
        article(vanity.name),
        vanity.name
    );
    piece(
        FurnitureKind::Washbasin,
        description,
        p,
        Vec3::new(w, d + 0.06, 1.75),
        h,
    )
}

fn potted_plant<R: Rng>(rng: &mut R) -> Furniture {
    let pot = palette::pick(rng, POT);
    let species = ["fern", "ficus", "palm", "monstera", "rubber"][rng.random_range(0..5)];
    let (r, ph) = (dim(rng, 0.14, 0.22), dim(rng, 0.25, 0.4));
    let height = dim(rng, 0.7, 1.4);
    let mut p = Parts::default();
    p.add(
        frustum_between(Vec3::ZERO, Vec3::new(0.0, 0.0, ph), r * 0.75, r, 14),
        pot,
    );
    p.add(
        cylinder_z(Vec3::new(0.0, 0.0, ph - 0.03), r - 0.01, 0.035, 14),
        fixed::SOIL,
    );
    p.add(
        cylinder_z(Vec3::new(0.0, 0.0, ph), 0.015, height - ph - 0.15, 6),
        fixed::SOIL,
    );
    let blobs = rng.random_range(3..=5);
    let spread = r + 0.1;
    for k in 0..blobs {
        let a = TAU * k as f32 / blobs as f32 + rng.random_range(0.0..0.5);
        let z = ph + (height - ph - 0.18) * rng.random_range(0.55..0.95);
        let c = Vec3::new(0.5 * spread * a.cos(), 0.5 * spread * a.sin(), z);
        p.add(
            ellipsoid(c, Vec3::new(0.5 * spread, 0.5 * spread, 0.18), 10, 5),
            fixed::LEAF,
        );
    }
    p.add(
        ellipsoid(
            Vec3::new(0.0, 0.0, height - 0.15),
            Vec3::new(0.18, 0.18, 0.15),
            10,
            5,
        ),
        fixed::LEAF,
    );
    let description = format!(
        "a potted {species} plant in {} {} pot",
        article(pot.name),
        pot.name
    );
    let s = 2.0 * spread;
    piece(
        FurnitureKind::PottedPlant,
        description,
        p,
        Vec3::new(s, s, height),
        ph,
    )
}

fn lamp<R: Rng>(rng: &mut R) -> Furniture {
    let shade = palette::pick(
        rng,
        &[fixed::CERAMIC, FABRIC[1], FABRIC[8], BRIGHT[3], FABRIC[6]],
    );
    let h = dim(rng, 1.45, 1.7);
    let mut p = Parts::default();
    p.add(cylinder_z(Vec3::ZERO, 0.15, 0.03, 16), fixed::DARK);
    p.add(
        cylinder_z(Vec3::new(0.0, 0.0, 0.03), 0.012, h - 0.3, 8),
        fixed::METAL,
    );
    p.add(
        frustum_between(
            Vec3::new(0.0, 0.0, h - 0.3),
            Vec3::new(0.0, 0.0, h),
            0.22,
            0.14,
            16,
        ),
        shade,
    );
    let description = format!(
        "a tall floor lamp with {} {} lampshade",
        article(shade.name),
        shade.name
    );
    piece(
        FurnitureKind::Lamp,
        description,
        p,
        Vec3::new(0.44, 0.44, h),
        h,
    )
}

fn bicycle<R: Rng>(rng: &mut R) -> Furniture {
    let frame = palette::pick(rng, BRIGHT);
    let (wr, tube) = (0.33, 0.018);
    let base = 1.05;
    let rear = Vec3::new(-base / 2.0, 0.0, wr + 0.005);
    let front = Vec3::new(base / 2.0, 0.0, wr + 0.005);
    let mut p = Parts::default();
    for hub in [rear, front] {
        p.add(torus(hub, Vec3::Y, wr - 0.015, 0.02, 24, 6), fixed::DARK);
        p.add(
            cylinder_between(
                hub - Vec3::new(0.0, 0.04, 0.0),
                hub + Vec3::new(0.0, 0.04, 0.0),
                0.025,
                8,
            ),
            fixed::METAL,
        );
        for k in 0..4 {
            let a = FRAC_PI_2 * k as f32 / 2.0;
            let dir = Vec3::new(a.cos(), 0.0, a.sin()) * (wr - 0.03);
            p.add(
                cylinder_between(hub - dir, hub + dir, 0.004, 4),
                fixed::METAL,
            );
        }
    }
    let crank = Vec3::new(-0.05, 0.0, wr - 0.02);
    let seat_top = Vec3::new(-0.22, 0.0, 0.85);
    let head = Vec3::new(0.38, 0.0, 0.85);
    let head_low = Vec3::new(0.42, 0.0, 0.68);
    for (a, b) in [
        (crank, seat_top),
        (crank, head_low),
        (seat_top - Vec3::new(-0.02, 0.0, 0.06), head),
        (rear, crank),
        (rear, seat_top - Vec3::new(-0.02, 0.0, 0.06)),
        (head_low, front),
        (head, head_low),
    ] {
        p.add(cylinder_between(a, b, tube, 8), frame);
    }
    p.add(
        cylinder_between(head, head + Vec3::new(-0.03, 0.0, 0.15), tube, 8),
        fixed::METAL,
    );
    let bar = head + Vec3::new(-0.03, 0.0, 0.15);
    p.add(
        cylinder_between(
            bar - Vec3::new(0.0, 0.24, 0.0),
            bar + Vec3::new(0.0, 0.24, 0.0),
            0.012,
            8,
        ),
        fixed::DARK,
    );
    p.add(
        cylinder_between(seat_top, seat_top + Vec3::new(0.0, 0.0, 0.08), 0.012, 8),
        fixed::METAL,
    );
    p.cube(
        [seat_top.x - 0.13, -0.07, seat_top.z + 0.08],
        [seat_top.x + 0.1, 0.07, seat_top.z + 0.13],
        fixed::DARK,
    );
    p.add(
        cylinder_between(
            crank - Vec3::new(0.0, 0.06, 0.0),
            crank + Vec3::new(0.0, 0.06, 0.0),
            0.08,
            12,
        ),
        fixed::METAL,
    );
    let description = format!(
        "{} {} bicycle with black tyres",
        article(frame.name),
        frame.name
    );
    let w = base + 2.0 * wr + 0.01;
    piece(
        FurnitureKind::Bicycle,
        description,
        p,
        Vec3::new(w, 0.5, 1.13),
        0.98,
    )
}

fn rug<R: Rng>(rng: &mut R) -> Furniture {
    let (w, d) = (dim(rng, 1.4, 2.4), dim(rng, 1.0, 1.7));
    let field = palette::pick(rng, FABRIC);
    let mut border = palette::pick(rng, &[FABRIC, BRIGHT].concat());
    if border == field {
        border = fixed::CERAMIC;
    }
    let b = 0.08;
    let mut p = Parts::default();
    p.cube([-w / 2.0, -d / 2.0, 0.0], [w / 2.0, d / 2.0, 0.008], border);
    p.cube(
        [-w / 2.0 + b, -d / 2.0 + b, 0.008],
        [w / 2.0 - b, d / 2.0 - b, 0.01],
        field,
    );
    let description = format!(
        "{} {} rectangular rug with {} {} border",
        article(field.name),
        field.name,
        article(border.name),
        border.name
    );
    piece(
        FurnitureKind::Rug,
        description,
        p,
        Vec3::new(w, d, 0.01),
        0.01,
    )
}

fn microwave<R: Rng>(rng: &mut R) -> Furniture {
    let color = palette::pick(rng, APPLIANCE);
    let (w, d, h) = (0.48, 0.36, 0.28);
    let mut p = Parts::default();
    p.cube([-w / 2.0, -d / 2.0, 0.0], [w / 2.0, d / 2.0, h], color);
    p.cube(
        [-w / 2.0 + 0.03, d / 2.0, 0.04],
        [w / 2.0 - 0.14, d / 2.0 + 0.005, h - 0.04],
        fixed::SCREEN,
    );
    p.cube(
        [w / 2.0 - 0.11, d / 2.0, 0.05],
        [w / 2.0 - 0.03, d / 2.0 + 0.005, h - 0.05],
        fixed::DARK,
    );
    let description = format!(
        "{} {} microwave oven with a dark glass door",
        article(color.name),
        color.name
    );
    piece(
        FurnitureKind::Microwave,
        description,
        p,
        Vec3::new(w, d + 0.01, h),
        h,
    )
}

fn washing_machine<R: Rng>(rng: &mut R) -> Furniture {
    let color = palette::pick(rng, &APPLIANCE[..2]);
    let (w, d, h) = (0.6, 0.6, 0.85);
    let mut p = Parts::default();
    p.cube([-w / 2.0, -d / 2.0, 0.0], [w / 2.0, d / 2.0, h], color);
    let c = Vec3::new(0.0, d / 2.0, 0.4);
    p.add(
        torus(c + Vec3::new(0.0, 0.02, 0.0), Vec3::Y, 0.17, 0.025, 20, 6),
        fixed::METAL,
    );
    p.add(
        cylinder_between(c, c + Vec3::new(0.0, 0.02, 0.0), 0.16, 20),
        fixed::SCREEN,
    );
    p.cube(
        [-w / 2.0 + 0.03, d / 2.0, h - 0.12],
        [w / 2.0 - 0.03, d / 2.0 + 0.01, h - 0.03],
        fixed::DARK,
    );
    let description = format!(
        "{} {} front-loading washing machine with a round door",
        article(color.name),
        color.name
    );
    piece(
        FurnitureKind::WashingMachine,
        description,
        p,
        Vec3::new(w, d + 0.1, h),
        h,
    )
}

fn trash_can<R: Rng>(rng: &mut R) -> Furniture {
    let color = palette::pick(rng, &[APPLIANCE[1], fixed::DARK, BRIGHT[2], BRIGHT[1]]);
    let (r, h) = (dim(rng, 0.14, 0.2), dim(rng, 0.4, 0.65));
    let mut p = Parts::default();
    p.add(cylinder_z(Vec3::ZERO, r, h, 16), color);
    p.add(
        cylinder_z(Vec3::new(0.0, 0.0, h), r + 0.01, 0.02, 16),
        fixed::DARK,
    );
    let description = format!(
        "{} {} cylindrical trash can with a lid",
        article(color.name),
        color.name
    );
    piece(
        FurnitureKind::TrashCan,
        description,
        p,
        Vec3::new(2.0 * r + 0.02, 2.0 * r + 0.02, h + 0.02),
        h + 0.02,
    )
}

fn whiteboard<R: Rng>(rng: &mut R) -> Furniture {
    let (w, bh) = (dim(rng, 1.2, 2.0), dim(rng, 0.9, 1.2));
    let z0 = 0.9;
    let mut p = Parts::default();
    p.cube(
        [-w / 2.0, -0.04, z0],
        [w / 2.0, -0.015, z0 + bh],
        fixed::METAL,
    );
    p.cube(
        [-w / 2.0 + 0.02, -0.015, z0 + 0.02],
        [w / 2.0 - 0.02, -0.01, z0 + bh - 0.02],
        fixed::BOARD,
    );
    p.cube(
        [-w / 2.0 + 0.1, -0.015, z0 - 0.02],
        [w / 2.0 - 0.1, 0.04, z0],
        fixed::METAL,
    );
    let description = format!(
        "a {:.1} m wide wall-mounted whiteboard with a marker tray",
        w
    );
    piece(
        FurnitureKind::Whiteboard,
        description,
        p,
        Vec3::new(w, 0.08, z0 + bh),
        z0 + bh,
    )
}

fn side_table<R: Rng>(rng: &mut R) -> Furniture {
    let wood = palette::pick(rng, WOOD);
    let (r, h) = (dim(rng, 0.22, 0.3), dim(rng, 0.5, 0.6));
    let mut p = Parts::default();
    p.add(cylinder_z(Vec3::ZERO, 0.16, 0.03, 16), wood);
    p.add(
        cylinder_z(Vec3::new(0.0, 0.0, 0.03), 0.03, h - 0.06, 10),
        wood,
    );
    p.add(cylinder_z(Vec3::new(0.0, 0.0, h - 0.03), r, 0.03, 20), wood);
    let description = format!(
        "a small round {} side table on a single pedestal",
        wood.name
    );
    piece(
        FurnitureKind::SideTable,
        description,
        p,
        Vec3::new(2.0 * r, 2.0 * r, h),
        h,
    )
}

fn shoe_rack<R: Rng>(rng: &mut R) -> Furniture {
    let color = palette::pick(rng, &[WOOD[0], WOOD[4], WOOD[5], fixed::METAL]);
    let (w, d, h) = (dim(rng, 0.6, 0.9), 0.3, 0.45);
    let mut p = Parts::default();
    for sx in [-1.0, 1.0] {
        let x = sx * (w / 2.0 - 0.01);
        p.cube([x - 0.01, -d / 2.0, 0.0], [x + 0.01, d / 2.0, h], color);
    }
    let mut pairs = 0;
    for z in [0.05, 0.25] {
        p.cube(
            [-w / 2.0 + 0.02, -d / 2.0, z],
            [w / 2.0 - 0.02, d / 2.0, z + 0.015],
            color,
        );
        let mut x = -w / 2.0 + 0.04;
        while x + 0.2 < w / 2.0 - 0.02 {
            if rng.random_bool(0.75) {
                let shoe = palette::pick(
                    rng,
                    &[fixed::DARK, FABRIC[1], BRIGHT[0], fixed::CERAMIC, WOOD[1]],
                );
                for k in 0..2 {
                    let x0 = x + k as f32 * 0.095;
                    p.cube(
                        [x0, -d / 2.0 + 0.02, z + 0.015],
                        [x0 + 0.085, d / 2.0 - 0.02, z + 0.1],
                        shoe,
                    );
                }
                pairs += 1;
            }
            x += 0.21;
        }
    }
    p.cube(
        [-w / 2.0 + 0.02, -d / 2.0, h - 0.02],
        [w / 2.0 - 0.02, d / 2.0, h],
        color,
    );
    let description = format!(
        "{} {} two-tier shoe rack holding {} pairs of shoes",
        article(color.name),
        color.name,
        number_word(pairs)
    );
    piece(
        FurnitureKind::ShoeRack,
        description,
        p,
        Vec3::new(w, d, h),
        h,
    )
}

fn piano<R: Rng>(rng: &mut R) -> Furniture {
    let color = palette::pick(rng, &[fixed::DARK, WOOD[1], WOOD[4]]);
    let (w, d, h) = (1.5, 0.6, dim(rng, 1.15, 1.3));
    let mut p = Parts::default();
    // Upright case, key bed with white and black keys, two legs under the keys.
    p.cube(
        [-w / 2.0, -d / 2.0, 0.0],
        [w / 2.0, -d / 2.0 + 0.3, h],
        color,
    );
    p.cube(
        [-w / 2.0, -d / 2.0 + 0.3, 0.66],
        [w / 2.0, d / 2.0 - 0.05, 0.74],
        color,
    );
    p.cube(
        [-w / 2.0 + 0.06, -d / 2.0 + 0.3, 0.74],
        [w / 2.0 - 0.06, -d / 2.0 + 0.45, 0.76],
        fixed::CERAMIC,
    );
    let keys = 36;
    let kw = (w - 0.12) / keys as f32;
    for k in 0..keys {
        if k % 7 == 2 || k % 7 == 6 {
            continue;
        }
        let x = -w / 2.0 + 0.06 + (k as f32 + 0.65) * kw;
        p.cube(
            [x, -d / 2.0 + 0.36, 0.76],
            [x + 0.6 * kw, -d / 2.0 + 0.45, 0.78],
            fixed::DARK,
        );
    }
    for sx in [-1.0, 1.0] {
        let x = sx * (w / 2.0 - 0.04);
        p.cube(
            [x - 0.03, d / 2.0 - 0.11, 0.0],
            [x + 0.03, d / 2.0 - 0.05, 0.66],
            color,
        );
    }
    p.cube(
        [-w / 2.0, -d / 2.0 + 0.3, 0.0],
        [w / 2.0, -d / 2.0 + 0.33, 0.2],
        color,
    );
    let description = format!(
        "{} {} upright piano with a keyboard of black and white keys",
        article(color.name),
        color.name
    );
    piece(FurnitureKind::Piano, description, p, Vec3::new(w, d, h), h)
}

fn ottoman<R: Rng>(rng: &mut R) -> Furniture {
    let fabric = palette::pick(rng, FABRIC);
    let round = rng.random_bool(0.5);
    let h = dim(rng, 0.38, 0.45);
    let mut p = Parts::default();
    let s = if round {
        let r = dim(rng, 0.25, 0.32);
        p.add(cylinder_z(Vec3::ZERO, r, h, 20), fabric);
        2.0 * r
    } else {
        let s = dim(rng, 0.5, 0.65);
        p.cube([-s / 2.0, -s / 2.0, 0.05], [s / 2.0, s / 2.0, h], fabric);
        p.legs(s, s, 0.05, 0.02, 0.05, fixed::DARK);
        s
    };
    let description = format!(
        "{} {} {} upholstered ottoman",
        article(fabric.name),
        fabric.name,
        if round { "round" } else { "square" }
    );
    piece(
        FurnitureKind::Ottoman,
        description,
        p,
        Vec3::new(s, s, h),
        h,
    )
}

fn laundry_basket<R: Rng>(rng: &mut R) -> Furniture {
    let color = palette::pick(rng, &[fixed::CERAMIC, BRIGHT[1], BRIGHT[7], WOOD[2]]);
    let (r, h) = (dim(rng, 0.2, 0.26), dim(rng, 0.45, 0.6));
    let mut p = Parts::default();
    p.add(
        frustum_between(Vec3::ZERO, Vec3::new(0.0, 0.0, h), r * 0.85, r, 16),
        color,
    );
    p.add(
        torus(Vec3::new(0.0, 0.0, h), Vec3::Z, r, 0.015, 20, 6),
        color,
    );
    p.add(
        ellipsoid(
            Vec3::new(0.0, 0.0, h),
            Vec3::new(r * 0.8, r * 0.8, 0.08),
            12,
            5,
        ),
        palette::pick(rng, FABRIC),
    );
    let description = format!(
        "{} {} laundry basket full of clothes",
        article(color.name),
        color.name
    );
    piece(
        FurnitureKind::LaundryBasket,
        description,
        p,
        Vec3::new(2.0 * r + 0.03, 2.0 * r + 0.03, h + 0.08),
        h,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn at_least_25_distinct_classes() {
        let mut labels: Vec<&str> = FurnitureKind::ALL.iter().map(|k| k.label()).collect();
        labels.sort();
        labels.dedup();
        assert!(labels.len() >= 25, "{}", labels.len());
        for required in [
            "sofa",
            "armchair",
            "bed",
            "nightstand",
            "wardrobe",
            "closet",
            "jacket",
            "bookshelf",
            "television",
            "tv stand",
            "dining table",
            "chair",
            "desk",
            "office chair",
            "computer",
            "refrigerator",
            "kitchen counter",
            "sink",
            "stove",
            "cabinet",
            "bathtub",
            "toilet",
            "washbasin",
            "potted plant",
            "lamp",
            "bicycle",
            "rug",
        ] {
            assert!(labels.contains(&required), "missing {required}");
        }
    }

    #[test]
    fn every_piece_fits_its_declared_footprint_and_stands_on_the_floor() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for _ in 0..20 {
            for &kind in FurnitureKind::ALL {
                let f = kind.build(&mut rng);
                assert_eq!(f.kind, kind);
                assert!(!f.meshes.is_empty() && f.meshes.iter().all(|m| !m.triangles.is_empty()));
                let last_word = kind.label().split(' ').next_back().unwrap();
                assert!(
                    f.description.to_lowercase().contains(last_word),
                    "{kind:?}: {}",
                    f.description
                );
                let (lo, hi) = f
                    .meshes
                    .iter()
                    .filter_map(Mesh::bounds)
                    .reduce(|(a, b), (c, d)| (a.min(c), b.max(d)))
                    .unwrap();
                let tol = 1e-5;
                let half = 0.5 * f.size;
                assert!(
                    lo.x >= -half.x - tol && hi.x <= half.x + tol,
                    "{kind:?} x {lo} {hi} {}",
                    f.size
                );
                assert!(
                    lo.y >= -half.y - tol && hi.y <= half.y + tol,
                    "{kind:?} y {lo} {hi} {}",
                    f.size
                );
                let floating = [
                    FurnitureKind::Cabinet,
                    FurnitureKind::Whiteboard,
                    FurnitureKind::Jacket,
                    FurnitureKind::Washbasin,
                ];
                assert!(
                    lo.z.abs() < 1e-4 || floating.contains(&kind),
                    "{kind:?} z {lo}"
                );
                assert!(hi.z <= f.size.z + tol, "{kind:?} top {hi} {}", f.size);
                // Every mesh is a union of closed primitives: its signed volume is positive.
                for m in &f.meshes {
                    let v: f32 = (0..m.triangles.len())
                        .map(|i| {
                            let [a, b, c] = m.triangle(i);
                            a.dot(b.cross(c)) / 6.0
                        })
                        .sum();
                    assert!(v > 0.0, "{kind:?} has an inward-facing part");
                }
            }
        }
    }

    #[test]
    fn closet_holds_jackets_inside_it() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let c = FurnitureKind::Closet.build(&mut rng);
        assert!(c.attachments.len() >= 2);
        assert!(c.description.contains("jackets"));
        for j in &c.attachments {
            assert_eq!(j.kind, FurnitureKind::Jacket);
            for m in &j.meshes {
                let (lo, hi) = m.bounds().unwrap();
                assert!(lo.x > -c.size.x / 2.0 && hi.x < c.size.x / 2.0);
                assert!(lo.z > 0.1 && hi.z < c.size.z);
            }
        }
    }
}
