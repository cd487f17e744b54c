//! The paper's home as data: rooms, walls, furniture, fixtures, the user in the wheelchair and
//! the movable objects' shapes and default places. `scene` turns this into rapier bodies.
//!
//! ```text
//!  y=5 +--------------------------------+----------+---------------------------+
//!      |bed             nightstand  dresser         | hallway  |fridge       counter|
//!      |(0.05-1.65,                    |          |                     |
//!      | 2.95-4.95)          switch *  |          D  kitchen doorway    |
//!      |curtain                        |          |          table      |
//!      |(west wall)   side table  door D          |        (8-9, 2-2.8) |
//!      |       user in wheelchair      |          |                     |
//!      |       (2.0-3.0, 1.18-1.82)    |          |                     |
//!      |              aquarium         |          |                     |
//!  y=0 +-------------------------------+----------+---------------------+
//!     x=0        bedroom             x=5        x=6.5   kitchen        x=10
//! ```
//!
//! World frame: x east, y north, z up, metres. The user faces east; their left is north.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// What a collider is, for collision rules, sensors' labels and drawing.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Kind {
    Floor,
    Wall,
    Furniture,
    Wheelchair,
    /// The user's body (torso, head): touching it is contact, not a collision.
    User,
    Door,
    /// Light switch, curtain, aquarium tank: things the tasks act on or look at.
    Fixture,
    /// A movable object (cup, lid, towels, can, tablet).
    Object,
    /// Masking tape on the table (flat, does not collide).
    Tape,
    Robot,
}

impl Kind {
    /// Whether the robot's links are stopped by (and count a collision against) this kind.
    pub fn blocks_robot(self) -> bool {
        matches!(
            self,
            Kind::Wall | Kind::Furniture | Kind::Wheelchair | Kind::Floor
        )
    }
}

/// An axis-aligned box (world, m).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Aabb {
    pub min: [f64; 3],
    pub max: [f64; 3],
}

impl Aabb {
    pub const fn new(min: [f64; 3], max: [f64; 3]) -> Self {
        Self { min, max }
    }
    pub fn centre(&self) -> Vector3<f64> {
        Vector3::new(
            (self.min[0] + self.max[0]) / 2.0,
            (self.min[1] + self.max[1]) / 2.0,
            (self.min[2] + self.max[2]) / 2.0,
        )
    }
    pub fn half_extents(&self) -> Vector3<f64> {
        Vector3::new(
            (self.max[0] - self.min[0]) / 2.0,
            (self.max[1] - self.min[1]) / 2.0,
            (self.max[2] - self.min[2]) / 2.0,
        )
    }
    pub fn contains(&self, p: Vector3<f64>) -> bool {
        (0..3).all(|i| p[i] >= self.min[i] && p[i] <= self.max[i])
    }
}

/// A fixed box of the home.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StaticBox {
    pub name: &'static str,
    pub kind: Kind,
    pub aabb: Aabb,
}

const fn sb(name: &'static str, kind: Kind, min: [f64; 3], max: [f64; 3]) -> StaticBox {
    StaticBox {
        name,
        kind,
        aabb: Aabb::new(min, max),
    }
}

pub const WALL_HEIGHT_M: f64 = 2.4;
const H: f64 = WALL_HEIGHT_M;

/// Table tops (m).
pub const SIDE_TABLE_TOP_M: f64 = 0.72;
pub const KITCHEN_TABLE_TOP_M: f64 = 0.75;
pub const BED_TOP_M: f64 = 0.55;
pub const DRESSER_TOP_M: f64 = 0.80;
pub const NIGHTSTAND_TOP_M: f64 = 0.60;

/// Walls, furniture and the wheelchair: everything fixed that the robot must not hit.
pub const STATIC_BOXES: &[StaticBox] = &[
    // Outer walls (0.1 m thick).
    sb(
        "wall-south",
        Kind::Wall,
        [-0.05, -0.05, 0.0],
        [10.05, 0.05, H],
    ),
    sb(
        "wall-north",
        Kind::Wall,
        [-0.05, 4.95, 0.0],
        [10.05, 5.05, H],
    ),
    sb("wall-west", Kind::Wall, [-0.05, 0.05, 0.0], [0.05, 4.95, H]),
    sb("wall-east", Kind::Wall, [9.95, 0.05, 0.0], [10.05, 4.95, H]),
    // Bedroom | hallway, door opening y 2.0–2.9.
    sb(
        "wall-bedroom-hall-s",
        Kind::Wall,
        [4.95, 0.05, 0.0],
        [5.05, 2.0, H],
    ),
    sb(
        "wall-bedroom-hall-n",
        Kind::Wall,
        [4.95, 2.9, 0.0],
        [5.05, 4.95, H],
    ),
    // Hallway | kitchen, open doorway y 3.0–4.0.
    sb(
        "wall-hall-kitchen-s",
        Kind::Wall,
        [6.45, 0.05, 0.0],
        [6.55, 3.0, H],
    ),
    sb(
        "wall-hall-kitchen-n",
        Kind::Wall,
        [6.45, 4.0, 0.0],
        [6.55, 4.95, H],
    ),
    // Bedroom.
    sb(
        "bed",
        Kind::Furniture,
        [0.05, 2.95, 0.0],
        [1.65, 4.95, BED_TOP_M],
    ),
    sb(
        "nightstand",
        Kind::Furniture,
        [1.7, 4.5, 0.0],
        [2.2, 4.95, NIGHTSTAND_TOP_M],
    ),
    sb(
        "dresser",
        Kind::Furniture,
        [2.5, 4.45, 0.0],
        [3.7, 4.95, DRESSER_TOP_M],
    ),
    sb(
        "side-table",
        Kind::Furniture,
        [2.6, 2.25, 0.0],
        [3.4, 2.85, SIDE_TABLE_TOP_M],
    ),
    sb(
        "aquarium-stand",
        Kind::Furniture,
        [3.6, 0.05, 0.0],
        [4.6, 0.45, 0.75],
    ),
    sb(
        "aquarium",
        Kind::Furniture,
        [3.65, 0.08, 0.75],
        [4.55, 0.42, 1.25],
    ),
    sb(
        "wheelchair",
        Kind::Wheelchair,
        [2.0, 1.18, 0.0],
        [3.0, 1.82, 0.55],
    ),
    sb(
        "wheelchair-back",
        Kind::Wheelchair,
        [2.0, 1.18, 0.55],
        [2.1, 1.82, 1.1],
    ),
    // Kitchen.
    sb(
        "kitchen-table",
        Kind::Furniture,
        [8.0, 2.0, 0.0],
        [9.0, 2.8, KITCHEN_TABLE_TOP_M],
    ),
    sb(
        "counter",
        Kind::Furniture,
        [9.35, 0.05, 0.0],
        [9.95, 4.95, 0.9],
    ),
    sb(
        "fridge",
        Kind::Furniture,
        [6.6, 4.25, 0.0],
        [7.3, 4.95, 1.8],
    ),
];

/// The user's body in the wheelchair (contact zones, not obstacles).
pub const USER_BOXES: &[StaticBox] = &[
    sb(
        "user-torso",
        Kind::User,
        [2.12, 1.28, 0.55],
        [2.42, 1.72, 1.12],
    ),
    sb("user-legs", Kind::User, [2.42, 1.3, 0.45], [2.95, 1.7, 0.6]),
];

/// The user's head: a sphere (centre, radius in m).
pub const USER_HEAD_CENTRE: [f64; 3] = [2.32, 1.5, 1.3];
pub const USER_HEAD_RADIUS_M: f64 = 0.11;

/// Points on the user the tasks use (world, m).
pub const USER_MOUTH: [f64; 3] = [2.43, 1.5, 1.25];
pub const USER_FACE: [f64; 3] = [2.44, 1.5, 1.31];
pub const USER_LEFT_SHOULDER: [f64; 3] = [2.26, 1.72, 1.1];
/// Where the user takes a handed-over object (in front of the chest, above the lap).
pub const USER_HANDOVER: [f64; 3] = [2.62, 1.5, 0.85];

/// The light switch plate on the bedroom's east wall and the zone a fingertip must enter.
pub const LIGHT_SWITCH: StaticBox = sb(
    "light-switch",
    Kind::Fixture,
    [4.935, 3.16, 1.06],
    [4.95, 3.24, 1.14],
);
pub const LIGHT_SWITCH_PRESS_ZONE: Aabb = Aabb::new([4.9, 3.15, 1.05], [4.95, 3.25, 1.15]);

/// Door between bedroom and hallway: hinge, leaf width and thickness (m); it opens into the
/// hallway (angle > 0 towards +x), limited to 0…100°.
pub const DOOR_HINGE: [f64; 2] = [5.0, 2.02];
pub const DOOR_WIDTH_M: f64 = 0.86;
pub const DOOR_THICKNESS_M: f64 = 0.04;
pub const DOOR_HEIGHT_M: f64 = 2.0;
pub const DOOR_MAX_RAD: f64 = 100.0 * std::f64::consts::PI / 180.0;

/// Curtain on the west wall's window: a rail along y at x = 0.12 from y 0.5 to 2.2; the
/// panel hangs from its leading edge to the north end (2.2). Open: edge at 1.8; closing moves
/// the edge south.
pub const CURTAIN_RAIL_X_M: f64 = 0.12;
pub const CURTAIN_NORTH_Y_M: f64 = 2.2;
pub const CURTAIN_CLOSED_Y_M: f64 = 0.5;
pub const CURTAIN_OPEN_Y_M: f64 = 1.8;
pub const CURTAIN_BOTTOM_M: f64 = 0.5;
pub const CURTAIN_TOP_M: f64 = 2.2;
/// The handle height range (m) of the curtain's leading edge a gripper can take.
pub const CURTAIN_HANDLE_Z: (f64, f64) = (0.7, 1.6);

/// Aquarium tank centre (m), the photo target.
pub fn aquarium_centre() -> Vector3<f64> {
    STATIC_BOXES
        .iter()
        .find(|b| b.name == "aquarium")
        .map(|b| b.aabb.centre())
        .unwrap_or_else(|| Vector3::new(4.1, 0.25, 1.0))
}

/// A fixed box by name.
pub fn static_box(name: &str) -> Option<&'static StaticBox> {
    STATIC_BOXES.iter().find(|b| b.name == name)
}

/// The movable objects.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ObjectId {
    Cup,
    Lid,
    SmallTowel,
    LargeTowel,
    EnergyDrink,
    Tablet,
}

/// Shape of an object, in its body frame (origin at the shape's centre, z up when resting).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ObjectShape {
    /// Upright cylinder.
    Cylinder {
        radius_m: f64,
        height_m: f64,
    },
    Box {
        half_m: [f64; 3],
    },
}

impl ObjectShape {
    /// Height of the shape's resting extent (m).
    pub fn height_m(&self) -> f64 {
        match *self {
            ObjectShape::Cylinder { height_m, .. } => height_m,
            ObjectShape::Box { half_m } => 2.0 * half_m[2],
        }
    }
}

/// An object's physical description.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObjectSpec {
    pub id: ObjectId,
    pub shape: ObjectShape,
    pub mass_kg: f64,
    /// The aperture the fingers stop at when closed on it (m).
    pub grasp_width_m: f64,
}

impl ObjectId {
    pub const ALL: [ObjectId; 6] = [
        ObjectId::Cup,
        ObjectId::Lid,
        ObjectId::SmallTowel,
        ObjectId::LargeTowel,
        ObjectId::EnergyDrink,
        ObjectId::Tablet,
    ];

    pub fn name(self) -> &'static str {
        match self {
            ObjectId::Cup => "cup",
            ObjectId::Lid => "lid",
            ObjectId::SmallTowel => "small-towel",
            ObjectId::LargeTowel => "large-towel",
            ObjectId::EnergyDrink => "energy-drink",
            ObjectId::Tablet => "tablet",
        }
    }

    pub fn parse(name: &str) -> Option<ObjectId> {
        ObjectId::ALL.into_iter().find(|o| o.name() == name)
    }

    pub fn spec(self) -> ObjectSpec {
        let (shape, mass_kg, grasp_width_m) = match self {
            // A 0.35 l cup of water; the straw is a point (see CUP_STRAW_TIP).
            ObjectId::Cup => (
                ObjectShape::Cylinder {
                    radius_m: 0.04,
                    height_m: 0.12,
                },
                0.35,
                0.08,
            ),
            ObjectId::Lid => (
                ObjectShape::Cylinder {
                    radius_m: 0.042,
                    height_m: 0.012,
                },
                0.02,
                0.084,
            ),
            // Folded towels are pinched: the fingers close to 2–3 cm of cloth.
            ObjectId::SmallTowel => (
                ObjectShape::Box {
                    half_m: [0.1, 0.07, 0.02],
                },
                0.1,
                0.02,
            ),
            ObjectId::LargeTowel => (
                ObjectShape::Box {
                    half_m: [0.2, 0.15, 0.04],
                },
                0.5,
                0.03,
            ),
            // A 473 ml can.
            ObjectId::EnergyDrink => (
                ObjectShape::Cylinder {
                    radius_m: 0.033,
                    height_m: 0.168,
                },
                0.5,
                0.066,
            ),
            // iPad mini, held by its edge.
            ObjectId::Tablet => (
                ObjectShape::Box {
                    half_m: [0.0975, 0.0675, 0.0032],
                },
                0.3,
                0.0064,
            ),
        };
        ObjectSpec {
            id: self,
            shape,
            mass_kg,
            grasp_width_m,
        }
    }

    /// Default resting place: (x, y, yaw) on a surface of height `surface_m`.
    pub fn default_place(self) -> Placement {
        match self {
            ObjectId::Cup => Placement::on(2.85, 2.55, 0.0, SIDE_TABLE_TOP_M),
            ObjectId::Lid => Placement::on(3.1, 2.45, 0.0, SIDE_TABLE_TOP_M),
            ObjectId::SmallTowel => Placement::on(2.8, 4.7, 0.0, DRESSER_TOP_M),
            ObjectId::LargeTowel => Placement::on(1.35, 3.6, 0.0, BED_TOP_M),
            ObjectId::EnergyDrink => Placement::on(8.2, 2.4, 0.0, KITCHEN_TABLE_TOP_M),
            ObjectId::Tablet => Placement::on(1.95, 4.72, 0.0, NIGHTSTAND_TOP_M),
        }
    }
}

/// The cup's straw tip in the cup's body frame (m): the straw rises 8 cm above the rim,
/// 1.5 cm off the axis.
pub const CUP_STRAW_TIP: [f64; 3] = [0.015, 0.0, 0.14];
/// The tablet's camera looks along the tablet's local +z (its back faces that way).
pub const TABLET_CAMERA_AXIS: [f64; 3] = [0.0, 0.0, 1.0];

/// Where an object rests: on a surface at height `surface_m`, at (x, y), turned by yaw.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Placement {
    pub x_m: f64,
    pub y_m: f64,
    pub yaw_rad: f64,
    pub surface_m: f64,
}

impl Placement {
    pub const fn on(x_m: f64, y_m: f64, yaw_rad: f64, surface_m: f64) -> Self {
        Self {
            x_m,
            y_m,
            yaw_rad,
            surface_m,
        }
    }
}

/// Tape pieces for the wipe task: five 5 × 2 cm pieces in a 0.2 m square on the side table.
pub const TAPE_PIECES: [[f64; 2]; 5] = [
    [2.9, 2.45],
    [3.1, 2.45],
    [3.0, 2.55],
    [2.9, 2.65],
    [3.1, 2.65],
];
pub const TAPE_HALF_M: [f64; 2] = [0.025, 0.01];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_user_and_tape_do_not_block_the_robot_walls_do() {
        assert!(Kind::Wall.blocks_robot() && Kind::Furniture.blocks_robot());
        assert!(
            !Kind::User.blocks_robot() && !Kind::Tape.blocks_robot() && !Kind::Door.blocks_robot()
        );
    }

    #[test]
    fn objects_rest_on_their_surfaces_inside_the_house() {
        for id in ObjectId::ALL {
            let p = id.default_place();
            assert!(
                p.x_m > 0.05 && p.x_m < 9.95 && p.y_m > 0.05 && p.y_m < 4.95,
                "{id:?}"
            );
            assert_eq!(ObjectId::parse(id.name()), Some(id));
        }
        for t in TAPE_PIECES {
            assert!(
                static_box("side-table")
                    .unwrap()
                    .aabb
                    .contains(Vector3::new(t[0], t[1], 0.5))
            );
        }
    }
}
