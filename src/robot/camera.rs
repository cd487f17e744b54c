//! Depth cameras by ray casting into the rapier scene: the head camera (D435i-like, on the
//! mast top, pan/tilt following the gripper) and the wrist camera (D405-like, on the gripper).
//! Each pixel gets a depth along the optical axis (m) and what it hit, so a view can shade the
//! user, objects, furniture and the robot differently.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::RobotError;
use super::home::{Kind, ObjectId};
use super::kinematics::{LinkId, LinkPoses};
use super::scene::{ColliderInfo, Scene};

/// Farthest depth reported (m).
pub const CAMERA_MAX_M: f64 = 10.0;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CameraId {
    Head,
    Wrist,
}

impl CameraId {
    /// Horizontal and vertical field of view (rad): D435i depth 87°×58°, D405 87°×58°; the
    /// head camera is given the D435i's colour 69°×42° as the user sees that image.
    pub fn fov_rad(self) -> (f64, f64) {
        match self {
            CameraId::Head => (69f64.to_radians(), 42f64.to_radians()),
            CameraId::Wrist => (87f64.to_radians(), 58f64.to_radians()),
        }
    }
}

/// What a pixel saw.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Hit {
    pub kind: Kind,
    pub object: Option<ObjectId>,
}

/// A depth image, row-major from the top-left.
#[derive(Clone, Debug, PartialEq)]
pub struct DepthImage {
    pub camera: CameraId,
    pub width: usize,
    pub height: usize,
    /// Depth along the optical axis (m); `f32::INFINITY` where nothing is within range.
    pub depth_m: Vec<f32>,
    pub hit: Vec<Option<Hit>>,
}

impl DepthImage {
    pub fn at(&self, x: usize, y: usize) -> Option<(f32, Option<Hit>)> {
        (x < self.width && y < self.height).then(|| {
            let i = y * self.width + x;
            (self.depth_m[i], self.hit[i])
        })
    }
}

/// The viewing direction of pixel (`col`, `row`) in the camera frame (x the optical axis, y
/// left, z up), scaled so its x component is 1: a pixel's 3-D point in the camera frame is
/// `depth_m × pixel_direction(…)`, since depth is measured along the optical axis. The exact
/// inverse of [`render`]'s ray for that pixel (back-projection for detectors and the
/// alignment assist).
pub fn pixel_direction(
    camera: CameraId,
    width: usize,
    height: usize,
    col: usize,
    row: usize,
) -> Vector3<f64> {
    let (hfov, vfov) = camera.fov_rad();
    let (tx, ty) = ((hfov / 2.0).tan(), (vfov / 2.0).tan());
    let u = 1.0 - 2.0 * (col as f64 + 0.5) / width.max(1) as f64;
    let v = 1.0 - 2.0 * (row as f64 + 0.5) / height.max(1) as f64;
    Vector3::new(1.0, u * tx, v * ty)
}

/// Renders one camera; the link carrying the camera is left out of its own view.
pub fn render(
    scene: &Scene,
    poses: &LinkPoses,
    camera: CameraId,
    width: usize,
    height: usize,
) -> Result<DepthImage, RobotError> {
    if width == 0 || height == 0 || width > 1024 || height > 1024 {
        return Err(RobotError::ImageSize { width, height });
    }
    let (pose, own) = match camera {
        CameraId::Head => (poses.head_camera, LinkId::Head),
        CameraId::Wrist => (poses.wrist_camera, LinkId::GripperBody),
    };
    let (hfov, vfov) = camera.fov_rad();
    let (tx, ty) = ((hfov / 2.0).tan(), (vfov / 2.0).tan());
    let pred = move |i: &ColliderInfo| i.link != Some(own);
    let origin = pose.translation.vector;
    let mut depth_m = Vec::with_capacity(width * height);
    let mut hit = Vec::with_capacity(width * height);
    for row in 0..height {
        let v = 1.0 - 2.0 * (row as f64 + 0.5) / height as f64;
        for col in 0..width {
            let u = 1.0 - 2.0 * (col as f64 + 0.5) / width as f64;
            // Camera frame: x optical axis, y left, z up.
            let d_cam = Vector3::new(1.0, u * tx, v * ty);
            let norm = d_cam.norm();
            let dir = pose.rotation * (d_cam / norm);
            match scene.cast_ray(origin, dir, CAMERA_MAX_M * norm, &pred) {
                Some((dist, h)) => {
                    depth_m.push((dist / norm) as f32);
                    hit.push(scene.info(h).map(|i| Hit {
                        kind: i.kind,
                        object: i.object,
                    }));
                }
                None => {
                    depth_m.push(f32::INFINITY);
                    hit.push(None);
                }
            }
        }
    }
    Ok(DepthImage {
        camera,
        width,
        height,
        depth_m,
        hit,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pixel_directions_span_the_field_of_view() {
        // Odd sizes: the middle pixel looks along the optical axis.
        assert!((pixel_direction(CameraId::Head, 5, 3, 2, 1) - Vector3::x()).norm() < 1e-12);
        // The top-left pixel's centre is half a pixel inside the field of view's corner; left
        // is +y, up is +z in the camera frame.
        let (w, h) = (80, 40);
        let d = pixel_direction(CameraId::Head, w, h, 0, 0);
        let (hfov, vfov) = CameraId::Head.fov_rad();
        let az = d.y.atan();
        let el = d.z.atan();
        let half_px_h = hfov / w as f64 / 2.0;
        let half_px_v = vfov / h as f64 / 2.0;
        assert!(az > 0.0 && (az - hfov / 2.0).abs() < half_px_h * 1.2);
        assert!(el > 0.0 && (el - vfov / 2.0).abs() < half_px_v * 1.2);
        assert_eq!(d.x, 1.0);
    }
}
