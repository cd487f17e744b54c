//! The home in rapier: fixed boxes, the user, the door, the curtain, dynamic objects and the
//! robot's links as kinematic bodies; conversions between our nalgebra poses and rapier's glam
//! poses; the queries the simulation needs (penetration, objects between the fingers, rays).

use std::f64::consts::FRAC_PI_2;

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use rapier3d::parry::query;
use rapier3d::prelude::*;

use super::home::{self, Kind, ObjectId, ObjectShape, Placement, StaticBox};
use super::kinematics::{LinkId, LinkPoses};

/// Contact queries look this far (m) beyond touching.
pub const NEAR_M: f64 = 0.01;

/// Physics step (s): the simulation's fixed 100 Hz.
pub const DT_S: f64 = 0.01;

/// Collision groups: the robot, movable objects, fixed environment, the door, and ghosts
/// (user body, tape, switch, curtain: visible to cameras, colliding with nothing).
pub(crate) const G_ROBOT: Group = Group::GROUP_1;
pub(crate) const G_OBJECT: Group = Group::GROUP_2;
pub(crate) const G_STATIC: Group = Group::GROUP_3;
pub(crate) const G_DOOR: Group = Group::GROUP_4;
pub(crate) const G_GHOST: Group = Group::GROUP_5;

/// What a collider stands for.
#[derive(Clone, Debug, PartialEq)]
pub struct ColliderInfo {
    pub kind: Kind,
    pub name: &'static str,
    pub object: Option<ObjectId>,
    pub link: Option<LinkId>,
}

/// An object's bodies in the world.
#[derive(Clone, Copy, Debug)]
pub(crate) struct ObjectBody {
    pub id: ObjectId,
    pub body: RigidBodyHandle,
    pub collider: ColliderHandle,
}

/// The rapier world of the home and the handles we keep.
pub struct Scene {
    pub(crate) world: PhysicsWorld,
    pub(crate) infos: Vec<ColliderInfo>,
    /// Indexed like [`LinkId::ALL`].
    pub(crate) links: Vec<(RigidBodyHandle, ColliderHandle)>,
    pub(crate) objects: Vec<ObjectBody>,
    pub(crate) door: RigidBodyHandle,
    pub(crate) curtain: RigidBodyHandle,
    pub(crate) curtain_collider: ColliderHandle,
}

pub(crate) fn to_pose(iso: &Isometry3<f64>) -> Pose {
    let t = iso.translation.vector.cast::<f32>();
    let q: UnitQuaternion<f32> = iso.rotation.cast::<f32>();
    Pose::from_parts(Vector::new(t.x, t.y, t.z), q.into())
}

pub(crate) fn from_pose(p: &Pose) -> Isometry3<f64> {
    let t = p.translation;
    let r = p.rotation;
    Isometry3::from_parts(
        Translation3::new(t.x as f64, t.y as f64, t.z as f64),
        UnitQuaternion::from_quaternion(Quaternion::new(
            r.w as f64, r.x as f64, r.y as f64, r.z as f64,
        )),
    )
}

pub(crate) fn v3(v: Vector3<f64>) -> Vector {
    Vector::new(v.x as f32, v.y as f32, v.z as f32)
}

fn groups(member: Group, filter: Group) -> InteractionGroups {
    InteractionGroups::new(member, filter, InteractionTestMode::And)
}

/// Collider for an object's shape, z up in the body frame.
pub(crate) fn object_collider(shape: &ObjectShape) -> ColliderBuilder {
    match *shape {
        ObjectShape::Cylinder { radius_m, height_m } => {
            ColliderBuilder::cylinder((height_m / 2.0) as f32, radius_m as f32)
                .rotation(Vector::new(FRAC_PI_2 as f32, 0.0, 0.0))
        }
        ObjectShape::Box { half_m } => {
            ColliderBuilder::cuboid(half_m[0] as f32, half_m[1] as f32, half_m[2] as f32)
        }
    }
}

/// The pose of an object resting on its placement.
pub(crate) fn placement_pose(id: ObjectId, p: &Placement) -> Isometry3<f64> {
    let h = id.spec().shape.height_m();
    Isometry3::from_parts(
        Translation3::new(p.x_m, p.y_m, p.surface_m + h / 2.0 + 0.001),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), p.yaw_rad),
    )
}

/// The door leaf's pose at an opening angle (rad, > 0 opens into the hallway).
pub(crate) fn door_pose(angle_rad: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(home::DOOR_HINGE[0], home::DOOR_HINGE[1], 0.0),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -angle_rad),
    )
}

/// The curtain panel's pose and half extents for a leading-edge position.
pub(crate) fn curtain_box(edge_y_m: f64) -> (Isometry3<f64>, [f64; 3]) {
    let half_y = ((home::CURTAIN_NORTH_Y_M - edge_y_m) / 2.0).max(0.01);
    let centre = Vector3::new(
        home::CURTAIN_RAIL_X_M,
        (home::CURTAIN_NORTH_Y_M + edge_y_m) / 2.0,
        (home::CURTAIN_BOTTOM_M + home::CURTAIN_TOP_M) / 2.0,
    );
    (
        Isometry3::translation(centre.x, centre.y, centre.z),
        [
            0.01,
            half_y,
            (home::CURTAIN_TOP_M - home::CURTAIN_BOTTOM_M) / 2.0,
        ],
    )
}

/// Inserts an object's body (dynamic, or kinematic while held) and collider.
fn insert_object(
    world: &mut PhysicsWorld,
    id: ObjectId,
    pose: &Isometry3<f64>,
    info: u128,
    kinematic: bool,
) -> ObjectBody {
    let spec = id.spec();
    let builder = if kinematic {
        RigidBodyBuilder::kinematic_position_based()
    } else {
        RigidBodyBuilder::dynamic()
    };
    let body = world.insert_body(
        builder
            .pose(to_pose(pose))
            .ccd_enabled(matches!(id, ObjectId::Lid | ObjectId::Tablet))
            .angular_damping(0.5)
            .linear_damping(0.1),
    );
    let collider = world.insert_collider(
        object_collider(&spec.shape)
            .mass(spec.mass_kg as f32)
            .friction(0.8)
            .restitution(0.0)
            .collision_groups(if kinematic {
                // Held: no contacts (our contact check keeps it out of furniture).
                groups(G_OBJECT, Group::NONE)
            } else {
                groups(G_OBJECT, G_ROBOT | G_OBJECT | G_STATIC | G_DOOR)
            })
            .user_data(info),
        Some(body),
    );
    ObjectBody { id, body, collider }
}

impl Scene {
    /// Replaces an object's body by a kinematic (held) or dynamic (free) one at its current
    /// pose (a fresh body starts with clean velocities and island membership).
    pub(crate) fn set_object_held(&mut self, id: ObjectId, held: bool) {
        let Some(k) = self.objects.iter().position(|o| o.id == id) else {
            return;
        };
        let o = self.objects[k];
        let Some(co) = self.world.colliders.get(o.collider) else {
            return;
        };
        let info = co.user_data;
        let Some(b) = self.world.bodies.get(o.body) else {
            return;
        };
        let pose = from_pose(b.position());
        self.world.remove_body_with_colliders(o.body, true);
        self.objects[k] = insert_object(&mut self.world, id, &pose, info, held);
    }

    /// Builds the home with the objects at the given places and the robot at its link poses.
    pub(crate) fn build(
        places: &[(ObjectId, Isometry3<f64>)],
        links: &LinkPoses,
        door_angle_rad: f64,
        curtain_edge_y_m: f64,
    ) -> Scene {
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::new(0.0, 0.0, -9.81);
        world.integration_parameters.dt = DT_S as f32;
        let mut infos = Vec::new();

        let add_info = |infos: &mut Vec<ColliderInfo>, info: ColliderInfo| -> u128 {
            infos.push(info);
            (infos.len() - 1) as u128
        };

        // Floor and fixed boxes on one fixed body.
        let ground = world.insert_body(RigidBodyBuilder::fixed());
        let floor_id = add_info(
            &mut infos,
            ColliderInfo {
                kind: Kind::Floor,
                name: "floor",
                object: None,
                link: None,
            },
        );
        world.insert_collider(
            ColliderBuilder::cuboid(6.0, 3.5, 0.05)
                .translation(Vector::new(5.0, 2.5, -0.05))
                .collision_groups(groups(G_STATIC, G_OBJECT))
                .friction(0.8)
                .user_data(floor_id),
            Some(ground),
        );
        let add_box = |world: &mut PhysicsWorld, infos: &mut Vec<ColliderInfo>, b: &StaticBox| {
            let ghost = matches!(b.kind, Kind::User | Kind::Fixture | Kind::Tape);
            let id = add_info(
                infos,
                ColliderInfo {
                    kind: b.kind,
                    name: b.name,
                    object: None,
                    link: None,
                },
            );
            let h = b.aabb.half_extents();
            let c = b.aabb.centre();
            let g = if ghost {
                groups(G_GHOST, Group::NONE)
            } else {
                groups(G_STATIC, G_OBJECT)
            };
            world.insert_collider(
                ColliderBuilder::cuboid(h.x as f32, h.y as f32, h.z as f32)
                    .translation(v3(c))
                    .collision_groups(g)
                    .friction(0.8)
                    .user_data(id),
                Some(ground),
            );
        };
        for b in home::STATIC_BOXES.iter().chain(home::USER_BOXES) {
            add_box(&mut world, &mut infos, b);
        }
        add_box(&mut world, &mut infos, &home::LIGHT_SWITCH);
        for (i, t) in home::TAPE_PIECES.iter().enumerate() {
            const NAMES: [&str; 5] = ["tape-1", "tape-2", "tape-3", "tape-4", "tape-5"];
            let z = home::SIDE_TABLE_TOP_M;
            add_box(
                &mut world,
                &mut infos,
                &StaticBox {
                    name: NAMES[i],
                    kind: Kind::Tape,
                    aabb: home::Aabb::new(
                        [t[0] - home::TAPE_HALF_M[0], t[1] - home::TAPE_HALF_M[1], z],
                        [
                            t[0] + home::TAPE_HALF_M[0],
                            t[1] + home::TAPE_HALF_M[1],
                            z + 0.001,
                        ],
                    ),
                },
            );
        }
        let head_id = add_info(
            &mut infos,
            ColliderInfo {
                kind: Kind::User,
                name: "user-head",
                object: None,
                link: None,
            },
        );
        let hc = home::USER_HEAD_CENTRE;
        world.insert_collider(
            ColliderBuilder::ball(home::USER_HEAD_RADIUS_M as f32)
                .translation(Vector::new(hc[0] as f32, hc[1] as f32, hc[2] as f32))
                .collision_groups(groups(G_GHOST, Group::NONE))
                .user_data(head_id),
            Some(ground),
        );

        // The door: a kinematic leaf we turn when the robot pushes it (see `sim`).
        let door_id = add_info(
            &mut infos,
            ColliderInfo {
                kind: Kind::Door,
                name: "door",
                object: None,
                link: None,
            },
        );
        let door = world.insert_body(
            RigidBodyBuilder::kinematic_position_based().pose(to_pose(&door_pose(door_angle_rad))),
        );
        world.insert_collider(
            ColliderBuilder::cuboid(
                (home::DOOR_THICKNESS_M / 2.0) as f32,
                (home::DOOR_WIDTH_M / 2.0) as f32,
                (home::DOOR_HEIGHT_M / 2.0) as f32,
            )
            .translation(Vector::new(
                0.0,
                (home::DOOR_WIDTH_M / 2.0) as f32,
                (home::DOOR_HEIGHT_M / 2.0) as f32,
            ))
            .collision_groups(groups(G_DOOR, G_OBJECT))
            .user_data(door_id),
            Some(door),
        );

        let curtain_id = add_info(
            &mut infos,
            ColliderInfo {
                kind: Kind::Fixture,
                name: "curtain",
                object: None,
                link: None,
            },
        );
        let (cpose, chalf) = curtain_box(curtain_edge_y_m);
        let curtain =
            world.insert_body(RigidBodyBuilder::kinematic_position_based().pose(to_pose(&cpose)));
        let curtain_collider = world.insert_collider(
            ColliderBuilder::cuboid(chalf[0] as f32, chalf[1] as f32, chalf[2] as f32)
                .collision_groups(groups(G_GHOST, Group::NONE))
                .user_data(curtain_id),
            Some(curtain),
        );

        // Objects.
        let mut objects = Vec::new();
        for &(id, pose) in places {
            let info = add_info(
                &mut infos,
                ColliderInfo {
                    kind: Kind::Object,
                    name: id.name(),
                    object: Some(id),
                    link: None,
                },
            );
            objects.push(insert_object(&mut world, id, &pose, info, false));
        }

        // Robot links: kinematic boxes posed from our forward kinematics every step.
        let mut link_handles = Vec::new();
        for (i, link) in LinkId::ALL.iter().enumerate() {
            let info = add_info(
                &mut infos,
                ColliderInfo {
                    kind: Kind::Robot,
                    name: link.name(),
                    object: None,
                    link: Some(*link),
                },
            );
            let h = link.half_extents_m();
            // Fingers do not push objects (grasping is sensed geometrically, see `grasp`).
            let filter = if matches!(link, LinkId::FingerLeft | LinkId::FingerRight) {
                G_DOOR
            } else {
                G_OBJECT | G_DOOR
            };
            let body = world.insert_body(
                RigidBodyBuilder::kinematic_position_based().pose(to_pose(&links.poses[i])),
            );
            let collider = world.insert_collider(
                ColliderBuilder::cuboid(h[0] as f32, h[1] as f32, h[2] as f32)
                    .collision_groups(groups(G_ROBOT, filter))
                    .friction(0.8)
                    .user_data(info),
                Some(body),
            );
            link_handles.push((body, collider));
        }

        Scene {
            world,
            infos,
            links: link_handles,
            objects,
            door,
            curtain,
            curtain_collider,
        }
    }

    pub fn info(&self, collider: ColliderHandle) -> Option<&ColliderInfo> {
        let c = self.world.colliders.get(collider)?;
        self.infos.get(c.user_data as usize)
    }

    pub(crate) fn object(&self, id: ObjectId) -> Option<&ObjectBody> {
        self.objects.iter().find(|o| o.id == id)
    }

    /// An object's world pose.
    pub fn object_pose(&self, id: ObjectId) -> Option<Isometry3<f64>> {
        let o = self.object(id)?;
        Some(from_pose(self.world.bodies.get(o.body)?.position()))
    }

    /// Poses the robot's kinematic links for the next step.
    pub(crate) fn set_link_poses(&mut self, poses: &LinkPoses) {
        for (i, (body, _)) in self.links.iter().enumerate() {
            if let Some(b) = self.world.bodies.get_mut(*body) {
                b.set_next_kinematic_position(to_pose(&poses.poses[i]));
            }
        }
    }

    /// Deepest penetration (m) of a box at a pose into colliders of the kinds `pred` accepts;
    /// negative values are the gap to the nearest within [`NEAR_M`], `-NEAR_M` if none.
    pub(crate) fn penetration(
        &self,
        pose: &Isometry3<f64>,
        half: [f64; 3],
        pred: impl Fn(&ColliderInfo) -> bool,
    ) -> f64 {
        let shape = Cuboid::new(Vector::new(half[0] as f32, half[1] as f32, half[2] as f32));
        self.penetration_shape(&to_pose(pose), &shape, pred)
    }

    pub(crate) fn penetration_shape(
        &self,
        pos: &Pose,
        shape: &dyn Shape,
        pred: impl Fn(&ColliderInfo) -> bool,
    ) -> f64 {
        let qp = self.world.query_pipeline();
        let mut deepest = -NEAR_M;
        let aabb = shape.compute_aabb(pos).loosened(NEAR_M as f32);
        for (_, co) in qp.intersect_aabb_conservative(aabb) {
            let Some(info) = self.infos.get(co.user_data as usize) else {
                continue;
            };
            if !pred(info) {
                continue;
            }
            if let Ok(Some(c)) =
                query::contact(pos, shape, co.position(), co.shape(), NEAR_M as f32)
            {
                deepest = deepest.max(-(c.dist as f64));
            }
        }
        deepest
    }

    /// Colliders intersecting a box at a pose that `pred` accepts.
    pub(crate) fn intersecting(
        &self,
        pose: &Isometry3<f64>,
        half: [f64; 3],
        pred: impl Fn(&ColliderInfo) -> bool,
    ) -> Vec<ColliderHandle> {
        let shape = Cuboid::new(Vector::new(half[0] as f32, half[1] as f32, half[2] as f32));
        let qp = self.world.query_pipeline();
        qp.intersect_shape(to_pose(pose), &shape)
            .filter(|(_, co)| self.infos.get(co.user_data as usize).is_some_and(&pred))
            .map(|(h, _)| h)
            .collect()
    }

    /// First hit of a ray (origin, unit direction, max distance in m) among colliders `pred`
    /// accepts: distance and the collider.
    pub(crate) fn cast_ray(
        &self,
        origin: Vector3<f64>,
        dir: Vector3<f64>,
        max_m: f64,
        pred: &dyn Fn(&ColliderInfo) -> bool,
    ) -> Option<(f64, ColliderHandle)> {
        let infos = &self.infos;
        let predicate =
            |_h: ColliderHandle, co: &Collider| infos.get(co.user_data as usize).is_some_and(pred);
        let filter = QueryFilter::default().predicate(&predicate);
        let qp = self.world.query_pipeline_with_filter(filter);
        let ray = Ray::new(v3(origin), v3(dir));
        qp.cast_ray(&ray, max_m as f32, true)
            .map(|(h, toi)| (toi as f64, h))
    }
}
