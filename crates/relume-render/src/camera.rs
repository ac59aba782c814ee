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
            fov_y: fov_y_degrees.to_radians(),
            near: distance * 1e-3,
            far: distance * 1e3,
        })
    }

    /// A camera that frames the box `[min, max]` from the front and a little above (from +Z,
    /// 15° up), with the whole bounding sphere inside the vertical and horizontal field of view.
    pub fn framing(min: Vec3, max: Vec3, fov_y_degrees: f32, aspect: f32) -> Result<Camera, Error> {
        let centre = (min + max) * 0.5;
        let radius = ((max - min).length() * 0.5).max(1e-6);
        let half = fov_y_degrees.to_radians() * 0.5;
        let half_x = (half.tan() * aspect.max(1e-3)).atan();
        let distance = radius / half.min(half_x).sin() * 1.05;
        let direction = Vec3::new(0.0, 15f32.to_radians().sin(), 15f32.to_radians().cos());
        Camera::look_at(centre + direction * distance, centre, Vec3::Y, fov_y_degrees)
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

    /// The camera orbited by `degrees` about the axis through `pivot` along its up vector.
    pub fn orbit(&self, pivot: Vec3, degrees: f32) -> Result<Camera, Error> {
        let q = glam::Quat::from_axis_angle(self.up, degrees.to_radians());
        let eye = pivot + q * (self.eye - pivot);
        let target = pivot + q * (self.eye + self.forward - pivot);
        let mut c = Camera::look_at(eye, target, self.up, self.fov_y.to_degrees())?;
        (c.near, c.far) = (self.near, self.far);
        Ok(c)
    }
}
