//! Material of the particles and geometry of the container.

use serde::{Deserialize, Serialize};

/// Material and size of the identical spheres, and the laws of their contacts
/// (Walton's three parameters, [`crate::collisions::ContactLaw`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ParticleProperties {
    /// Particle diameter d_p \[m\].
    pub diameter: f64,
    /// Particle density rho_p [kg/m^3].
    pub density: f64,
    /// Particle-particle restitution coefficient e \[-\].
    pub restitution: f64,
    /// Particle-wall restitution coefficient e_w \[-\].
    pub wall_restitution: f64,
    /// Particle-particle Coulomb friction coefficient mu \[-\] (0: smooth).
    pub friction: f64,
    /// Particle-particle tangential restitution beta0 \[-\], in `[-1, 1]`.
    pub tangential_restitution: f64,
    /// Particle-wall Coulomb friction coefficient mu_w \[-\] (0: smooth).
    pub wall_friction: f64,
    /// Particle-wall tangential restitution beta0_w \[-\], in `[-1, 1]`.
    pub wall_tangential_restitution: f64,
}

impl ParticleProperties {
    /// The paper's particles (docs/model.md §1.2): d_p = 3 mm, rho_p = 900 kg/m^3,
    /// e = e_w = 0.9, smooth (mu = mu_w = 0; beta0 = beta0_w = 0.33, Hoomans et al.
    /// 1996, acts only with friction).
    pub fn paper() -> Self {
        ParticleProperties {
            diameter: 0.003,
            density: 900.0,
            restitution: 0.9,
            wall_restitution: 0.9,
            friction: 0.0,
            tangential_restitution: 0.33,
            wall_friction: 0.0,
            wall_tangential_restitution: 0.33,
        }
    }
    /// The law of particle-particle contacts.
    pub fn pair_law(&self) -> ContactLaw {
        ContactLaw {
            restitution: self.restitution,
            friction: self.friction,
            tangential_restitution: self.tangential_restitution,
        }
    }
    /// The law of particle-wall contacts.
    pub fn wall_law(&self) -> ContactLaw {
        ContactLaw {
            restitution: self.wall_restitution,
            friction: self.wall_friction,
            tangential_restitution: self.wall_tangential_restitution,
        }
    }
    /// Whether any contact has friction (so that spins can change).
    pub fn has_friction(&self) -> bool {
        self.friction != 0.0 || self.wall_friction != 0.0
    }
    /// Moment of inertia of the solid sphere, I = 2/5 m r_p^2 [kg m^2].
    pub fn moment_of_inertia(&self) -> f64 {
        INERTIA_FACTOR * self.mass() * self.radius().powi(2)
    }
    /// Radius r_p = d_p / 2 \[m\].
    pub fn radius(&self) -> f64 {
        0.5 * self.diameter
    }
    /// Sphere volume V_p = pi d_p^3 / 6 [m^3].
    pub fn volume(&self) -> f64 {
        std::f64::consts::PI * self.diameter.powi(3) / 6.0
    }
    /// Sphere mass m = rho_p pi d_p^3 / 6 \[kg\].
    pub fn mass(&self) -> f64 {
        self.density * self.volume()
    }
    /// Area of the disk the sphere cuts in the plane, pi d_p^2 / 4 [m^2].
    pub fn disk_area(&self) -> f64 {
        std::f64::consts::PI * self.diameter * self.diameter / 4.0
    }
}

/// What bounds the pipe along its axis `y`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Axial {
    /// `y` periodic over `[0, H)`: a particle leaving the top re-enters at the bottom
    /// with the same `x` and velocity.
    Periodic,
    /// Walls at `y = 0` and `y = H`.
    Closed,
}

/// The 2-D pipe: walls at `x = 0` and `x = W`, axis `0 <= y < H`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Container {
    /// Pipe width W \[m\].
    pub width: f64,
    /// Pipe length H \[m\].
    pub height: f64,
    /// Periodic or closed along `y`.
    pub axial: Axial,
}

impl Container {
    /// The paper's periodic pipe (docs/model.md §1.2): W = 0.06 m, H = 0.9 m.
    pub fn paper() -> Self {
        Container {
            width: 0.06,
            height: 0.9,
            axial: Axial::Periodic,
        }
    }
    /// Whether `y` is periodic.
    #[inline]
    pub fn is_periodic(&self) -> bool {
        self.axial == Axial::Periodic
    }
    /// Axial separation `dy` reduced to its nearest periodic image (minimum image).
    #[inline]
    pub fn nearest_image(&self, dy: f64) -> f64 {
        if !self.is_periodic() {
            dy
        } else if dy > 0.5 * self.height {
            dy - self.height
        } else if dy < -0.5 * self.height {
            dy + self.height
        } else {
            dy
        }
    }
    /// Wraps an axial position into `[0, H)` when periodic.
    #[inline]
    pub fn wrap_y(&self, y: f64) -> f64 {
        if self.is_periodic() {
            crate::periodic::wrap(y, self.height)
        } else {
            y
        }
    }
}

/// Moment of inertia of a solid sphere over `m R^2`: `I = K m R^2`, `K = 2/5`.
pub const INERTIA_FACTOR: f64 = 0.4;

/// Walton's three parameters of one kind of contact (pairs, or a particle and a wall).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ContactLaw {
    /// Normal restitution coefficient e \[-\], in `[0, 1]`.
    pub restitution: f64,
    /// Coulomb friction coefficient mu \[-\], `>= 0`.
    pub friction: f64,
    /// Tangential restitution coefficient beta0 \[-\], in `[-1, 1]`: a sticking
    /// collision reverses the contact point's tangential velocity times `beta0`
    /// (`-1`: untouched, as smooth; `0`: rolling; `1`: perfectly rough).
    pub tangential_restitution: f64,
}

impl ContactLaw {
    /// The law of smooth spheres with restitution `e` (no friction).
    pub fn smooth(restitution: f64) -> Self {
        ContactLaw {
            restitution,
            friction: 0.0,
            tangential_restitution: -1.0,
        }
    }

    /// Whether the law has no friction (only the normal impulse acts).
    #[inline]
    pub fn is_smooth(&self) -> bool {
        self.friction == 0.0
    }

    /// The sticking threshold of `|v_t| / |v_n|`: `(1 + 1/K) mu (1 + e) / (1 + beta0)`
    /// (`7/2 mu (1 + e)/(1 + beta0)` for spheres; infinite for `beta0 = -1`).
    pub fn sticking_threshold(&self) -> f64 {
        (1.0 + 1.0 / INERTIA_FACTOR) * self.friction * (1.0 + self.restitution)
            / (1.0 + self.tangential_restitution)
    }
}
