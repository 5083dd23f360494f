//! Inputs, state and step report of the 3-D gas.

use crate::grid3d::Grid3;
use serde::{Deserialize, Serialize};

/// Everything the 3-D gas carries from one step to the next.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GasState3 {
    /// Velocity u across the pipe (x) on the x-faces [m/s] (walls and closed faces 0).
    pub u: Vec<f64>,
    /// Velocity w across the pipe (z) on the z-faces [m/s] (walls and closed faces 0).
    pub w: Vec<f64>,
    /// Axial velocity v on the y-faces [m/s] (blocked cells 0).
    pub v: Vec<f64>,
    /// Periodic pressure p' \[Pa\] at the cell centres, zero mean over the open cells;
    /// the full pressure is `p_0 - G y + p'`.
    pub pressure: Vec<f64>,
    /// Cell voidage eps of the last step (the old level of d(eps)/dt) \[-\].
    pub voidage: Vec<f64>,
    /// Mean driving pressure gradient G [Pa/m].
    pub driving_gradient: f64,
    /// Gas time \[s\].
    pub time: f64,
    /// The velocities and G one step back (empty before the first step), from which
    /// the next step's first iterate is extrapolated.
    pub previous: Previous3,
}

/// The gas one step back: `u, w, v` [m/s] and G [Pa/m].
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct Previous3 {
    pub u: Vec<f64>,
    pub w: Vec<f64>,
    pub v: Vec<f64>,
    pub driving_gradient: f64,
}

/// The particles' action on the gas, integrated over each face's control volume: the
/// force on the gas of face f is `-(K_f u_f - M_f)`, `M_f = K_f w_f` (implicit drag:
/// `K_f` joins `a_P`, `M_f` joins `b`), as [`crate::gas::ParticleSource`] in 2-D.
#[derive(Clone, Debug, PartialEq)]
pub struct ParticleSource3 {
    /// K_f on the x-faces [kg/s].
    pub x_face_coefficient: Vec<f64>,
    /// M_f = K_f w_f on the x-faces \[N\].
    pub x_face_momentum: Vec<f64>,
    /// K_f on the z-faces [kg/s].
    pub z_face_coefficient: Vec<f64>,
    /// M_f on the z-faces \[N\].
    pub z_face_momentum: Vec<f64>,
    /// K_f on the y-faces [kg/s].
    pub y_face_coefficient: Vec<f64>,
    /// M_f on the y-faces \[N\].
    pub y_face_momentum: Vec<f64>,
    /// Open-section mean solids superficial velocity `<(1 - eps) v_s>` [m/s] (the
    /// mixture-flux drive only).
    pub solids_superficial_velocity: f64,
}

impl ParticleSource3 {
    /// No particles: all coefficients zero.
    pub fn none(grid: &Grid3) -> Self {
        let (x, z, y) = (
            grid.x_face_count(),
            grid.z_face_count(),
            grid.y_face_count(),
        );
        ParticleSource3 {
            x_face_coefficient: vec![0.0; x],
            x_face_momentum: vec![0.0; x],
            z_face_coefficient: vec![0.0; z],
            z_face_momentum: vec![0.0; z],
            y_face_coefficient: vec![0.0; y],
            y_face_momentum: vec![0.0; y],
            solids_superficial_velocity: 0.0,
        }
    }
}

/// What one 3-D gas step did.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GasStepReport3 {
    /// SIMPLER iterations.
    pub outer_iterations: usize,
    /// Krylov iterations summed over every linear solve.
    pub linear_iterations: usize,
    /// Continuity residual of the final velocities: the largest open cell's imbalance
    /// `(eps - eps_old) V / dt + sum eps_f u_f A_f` (mean removed) over `U dx dz`, U the
    /// velocity scale \[-\].
    pub mass_residual: f64,
    /// Superficial velocity over the open section, `sum eps_f v A_f dy / (A_open H)`
    /// [m/s].
    pub superficial_velocity: f64,
    /// Mean axial velocity over the open section, `sum v A_f dy / (A_open H)` [m/s].
    pub mean_axial_velocity: f64,
    /// Driving gradient G [Pa/m] at the end of the step.
    pub driving_gradient: f64,
    /// Mean volumetric imbalance removed from the pressure equations,
    /// `sum (eps - eps_old) V / dt` [m^3/s].
    pub removed_imbalance: f64,
    /// Momentum control volumes whose net inflow was partly deferred to the latest
    /// iterate in the last iteration (beyond half the transient term).
    pub deferred_faces: usize,
}

/// Axial forces on the gas \[N\] over the whole pipe (docs/model.md §10.4).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct AxialForces3 {
    /// Driving gradient, `G sum eps_f V_f` over the y-faces' open volumes.
    pub driving: f64,
    /// Gas weight, `-rho_g g sum eps_f V_f`.
    pub gravity: f64,
    /// Wall shear, `-sum c_w v`, `c_w` each y-face's wall conductance (flat walls at
    /// half a cell, the round wall at the cut cell's centroid distance).
    pub wall_shear: f64,
    /// Particles, `sum (M_f - K_f v_f)`.
    pub particles: f64,
    /// `sum eps_f A_f (p'_S - p'_N)`: the periodic pressure acting through voidage
    /// gradients (zero for uniform voidage).
    pub pressure_voidage: f64,
}

impl AxialForces3 {
    /// Sum of all parts \[N\].
    pub fn total(&self) -> f64 {
        self.driving + self.gravity + self.wall_shear + self.particles + self.pressure_voidage
    }
}
