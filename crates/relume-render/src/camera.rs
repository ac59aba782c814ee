//! A pinhole camera: where it is, where it looks, and how world space projects onto the film.

use glam::{Mat4, Vec3};
use relume_probe::Direction;

use crate::{Error, ErrorKind};

/// A perspective camera. Built only through [`Camera::look_at`] or [`Camera::framing`], so its
/// frame is always orthonormal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    eye: Vec3,
    forward: Vec3,
    right: Vec3,
    up: Vec3,
    /// The world's up that `look_at` was given, unit length: what a turntable turns about.
    world_up: Vec3,
    fov_y: f32,
    near: f32,
    far: f32,
}

impl Camera {
    /// A camera at `eye` looking at `target`, with `up` giving the roll and `fov_y_degrees` the
    /// vertical field of view. Fails when eye and target coincide, when `up` is parallel to the
    /// view direction, or when the field of view is not in (0°, 180°).
    pub fn look_at(eye: Vec3, target: Vec3, up: Vec3, fov_y_degrees: f32) -> Result<Camera, Error> {
        if !(eye.is_finite() && target.is_finite() && up.is_finite()) {
            return Err(Error::new("camera", ErrorKind::BadCamera, "eye, target and up must be finite"));
        }
        if !(target - eye).length_squared().is_finite() {
            return Err(Error::new(
                "camera",
                ErrorKind::BadCamera,
                format!("the eye {eye} is too far from the target {target} to aim in single precision"),
            ));
        }
        let forward = (target - eye).normalize_or_zero();
        if forward == Vec3::ZERO {
            return Err(Error::new(
                "camera",
                ErrorKind::BadCamera,
                "the eye and the target are the same point",
            ));
        }
        let right = forward.cross(up).normalize_or_zero();
        if right.length_squared() < 0.5 || forward.cross(up.normalize_or_zero()).length() < 1e-3 {
            return Err(Error::new(
                "camera",
                ErrorKind::BadCamera,
                format!("the up vector {up} is zero or parallel to the view direction {forward}"),
            ));
        }
        if !(fov_y_degrees > 0.0 && fov_y_degrees < 180.0) {
            return Err(Error::new(
                "camera",
                ErrorKind::BadCamera,
                format!("field of view {fov_y_degrees}° is not in (0, 180)"),
            ));
        }
        let distance = (target - eye).length();
        Ok(Camera {
            eye,
            forward,
            right,
            up: right.cross(forward),
            world_up: up.normalize(),
            fov_y: fov_y_degrees.to_radians(),
            near: distance * 1e-3,
            far: distance * 1e3,
        })
    }

    /// A camera that frames the box `[min, max]` from +Z and a little above (15° up), with the
    /// whole bounding sphere inside the vertical and horizontal field of view.
    pub fn framing(min: Vec3, max: Vec3, fov_y_degrees: f32, aspect: f32) -> Result<Camera, Error> {
        Camera::framing_from(min, max, fov_y_degrees, aspect, Aim::DEFAULT)
    }

    /// As [`Camera::framing`], from the side and with the up that `aim` gives rather than +Z
    /// and +Y.
    pub fn framing_from(
        min: Vec3,
        max: Vec3,
        fov_y_degrees: f32,
        aspect: f32,
        aim: Aim,
    ) -> Result<Camera, Error> {
        let centre = (min + max) * 0.5;
        let radius = ((max - min).length() * 0.5).max(1e-6);
        let half = fov_y_degrees.to_radians() * 0.5;
        let half_x = (half.tan() * aspect.max(1e-3)).atan();
        let distance = radius / half.min(half_x).sin() * 1.05;
        let up = aim.up.vec();
        // The front made level: a front along the up has no side to be seen from.
        let level = (aim.front.vec() - up * aim.front.dot(aim.up)).normalize_or(up.any_orthonormal_vector());
        let direction = level * 15f32.to_radians().cos() + up * 15f32.to_radians().sin();
        Camera::look_at(centre + direction * distance, centre, up, fov_y_degrees)
    }

    /// The eye point.
    pub fn eye(&self) -> Vec3 {
        self.eye
    }

    /// The camera's up vector, orthogonal to the view direction.
    pub fn up(&self) -> Vec3 {
        self.up
    }

    /// The unit view direction.
    pub fn forward(&self) -> Vec3 {
        self.forward
    }

    /// World to clip space (glam's `perspective_rh`, depth in [0, 1]) for a film of `aspect`.
    pub fn clip_from_world(&self, aspect: f32) -> Mat4 {
        Mat4::perspective_rh(self.fov_y, aspect, self.near, self.far)
            * Mat4::look_to_rh(self.eye, self.forward, self.up)
    }

    /// The direction of the ray through film point (`x`, `y`) in pixels of a `width × height`
    /// film, (0, 0) its top-left corner.
    pub fn ray_direction(&self, x: f32, y: f32, width: usize, height: usize) -> Direction {
        let t = (self.fov_y * 0.5).tan();
        let aspect = width as f32 / height.max(1) as f32;
        let sx = (2.0 * x / width as f32 - 1.0) * t * aspect;
        let sy = (1.0 - 2.0 * y / height as f32) * t;
        Direction::new(self.forward + self.right * sx + self.up * sy).unwrap_or(Direction::Z)
    }

    /// The camera orbited by `degrees` about the axis through `pivot` along the world's up, as
    /// a turntable turns: the eye keeps its height. The film's up leans with a camera that
    /// looks down, and an orbit about it would take the eye below the object.
    pub fn orbit(&self, pivot: Vec3, degrees: f32) -> Result<Camera, Error> {
        let q = glam::Quat::from_axis_angle(self.world_up, degrees.to_radians());
        let eye = pivot + q * (self.eye - pivot);
        let target = pivot + q * (self.eye + self.forward - pivot);
        let mut c = Camera::look_at(eye, target, self.world_up, self.fov_y.to_degrees())?;
        (c.near, c.far) = (self.near, self.far);
        Ok(c)
    }
}

/// Where a framing camera stands: the side of the box it looks at, and the world's up, along
/// which it rises 15° above the level.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aim {
    /// The side of the box the camera is on.
    pub front: Direction,
    /// The world's up.
    pub up: Direction,
}

impl Aim {
    /// From +Z with +Y up: the world's convention, and glTF's front.
    pub const DEFAULT: Aim = Aim { front: Direction::Z, up: Direction::Y };
}

/// The level axis a mesh shows most of itself along, of the two world axes most nearly level
/// under `up` (Z and X for +Y up, X and Y for +Z up): the second when its projected area passes
/// the first's, else the first. A closed mesh shows the same area from opposite sides, so only
/// the axis is known from the geometry, not its sign: a long animal or car is seen in profile.
/// glTF states its front (+Z); OBJ has no such convention.
pub fn front_of(mesh: &relume_raster::Mesh, up: Direction) -> Direction {
    let mut axes = [Direction::Z, Direction::X, Direction::Y];
    // Stable, so that a tie keeps Z before X before Y.
    axes.sort_by(|a, b| a.dot(up).abs().total_cmp(&b.dot(up).abs()));
    let [first, second, _] = axes;
    let (mut along_first, mut along_second) = (0.0f64, 0.0f64);
    for t in &mesh.triangles {
        let p = t.map(|i| mesh.positions[i as usize]);
        // Half the cross product: the area vector, along the geometric normal.
        let a = (p[1] - p[0]).cross(p[2] - p[0]) * 0.5;
        along_first += a.dot(first.vec()).abs() as f64;
        along_second += a.dot(second.vec()).abs() as f64;
    }
    if along_second > along_first * 1.001 { second } else { first }
}
