//! Interphase momentum exchange on the 3-D staggered grid: the 3-D form of
//! [`super::exchange`] (docs/model.md §4.2, §10).
//!
//! Sphere `k` has the exchange coefficient `c_k = V_p beta_k / (1 - eps_k)` [kg/s] and
//! velocity `v_k`; with its trilinear weights `w_kf` ([`super::interpolation3d`]):
//! - drag on the sphere, per component: `F_k = c_k (sum_f w_kf u_f - v_k)` \[N\];
//! - per face `f` of each velocity component: `K_f = sum_k w_kf c_k` [kg/s] and
//!   `M_f = sum_k w_kf c_k v_k` \[N\]; the force on the gas there is `-(K_f u_f - M_f)`.
//!
//! As `sum_f w_kf = 1`, `sum_k F_k = sum_f (K_f u_f - M_f)` for each component: the gas
//! loses exactly what the spheres gain, to round-off.

use super::interpolation3d::{InterpolationWeights3, Stencil8};
use crate::grid3d::Grid3;

/// The gas fields the exchange reads: velocities on their faces, cell voidage.
#[derive(Debug, Clone, Copy)]
pub struct GasFields3<'a> {
    /// `u` on the x-faces [m/s].
    pub u: &'a [f64],
    /// `w` on the z-faces [m/s].
    pub w: &'a [f64],
    /// `v` (axial) on the y-faces [m/s].
    pub v: &'a [f64],
    /// Cell voidage eps \[-\].
    pub voidage: &'a [f64],
}

/// Face sums `K_f` and `M_f` of one velocity component.
#[derive(Debug, Clone, Default)]
pub struct FaceSums {
    /// `K_f = sum_k w_kf c_k` [kg/s].
    pub coefficient: Vec<f64>,
    /// `M_f = sum_k w_kf c_k v_k` \[N\].
    pub momentum: Vec<f64>,
}

impl FaceSums {
    fn sized(count: usize) -> Self {
        FaceSums {
            coefficient: vec![0.0; count],
            momentum: vec![0.0; count],
        }
    }
    fn clear(&mut self) {
        self.coefficient.fill(0.0);
        self.momentum.fill(0.0);
    }
    #[inline]
    fn spread(&mut self, stencil: &Stencil8, c: f64, velocity: f64) {
        for (&f, &w) in stencil.index.iter().zip(&stencil.weight) {
            self.coefficient[f] += w * c;
            self.momentum[f] += w * c * velocity;
        }
    }
    /// `sum_f -(K_f u_f - M_f)`: the force of the spheres on the gas \[N\].
    pub fn force_on_gas(&self, velocity: &[f64]) -> f64 {
        let mut sum = 0.0;
        for ((k, m), u) in self.coefficient.iter().zip(&self.momentum).zip(velocity) {
            sum -= k * u - m;
        }
        sum
    }
}

/// The exchange coefficients of the spheres and the face sums of the three components.
#[derive(Debug, Clone)]
pub struct MomentumExchange3 {
    /// Per sphere, `c_k` [kg/s].
    pub coefficient: Vec<f64>,
    /// On the x-faces (u).
    pub x_faces: FaceSums,
    /// On the z-faces (w).
    pub z_faces: FaceSums,
    /// On the y-faces (v).
    pub y_faces: FaceSums,
}

impl MomentumExchange3 {
    /// Workspaces for `grid`.
    pub fn new(grid: &Grid3) -> Self {
        MomentumExchange3 {
            coefficient: Vec::new(),
            x_faces: FaceSums::sized(grid.x_face_count()),
            z_faces: FaceSums::sized(grid.z_face_count()),
            y_faces: FaceSums::sized(grid.y_face_count()),
        }
    }

    /// `c_k = coefficient_at(eps_k, |u_k - v_k|)` at the gas velocity interpolated with
    /// `weights` and each sphere's velocity `(vx, vy, vz)`; then the face sums.
    pub fn accumulate_at_slip(
        &mut self,
        weights: &InterpolationWeights3,
        gas: GasFields3,
        (vx, vy, vz): (&[f64], &[f64], &[f64]),
        coefficient_at: impl Fn(f64, f64) -> f64,
    ) {
        let stencils = weights.all();
        let n = stencils.len();
        assert!(
            vx.len() == n && vy.len() == n && vz.len() == n,
            "one velocity per sphere"
        );
        self.coefficient.resize(n, 0.0);
        self.x_faces.clear();
        self.z_faces.clear();
        self.y_faces.clear();
        for (k, s) in stencils.iter().enumerate() {
            let slip = [
                s.x_face.apply(gas.u) - vx[k],
                s.y_face.apply(gas.v) - vy[k],
                s.z_face.apply(gas.w) - vz[k],
            ];
            let speed = (slip[0] * slip[0] + slip[1] * slip[1] + slip[2] * slip[2]).sqrt();
            let c = coefficient_at(s.cell.apply(gas.voidage), speed);
            self.coefficient[k] = c;
            self.x_faces.spread(&s.x_face, c, vx[k]);
            self.z_faces.spread(&s.z_face, c, vz[k]);
            self.y_faces.spread(&s.y_face, c, vy[k]);
        }
    }

    /// Drag on each sphere `[F_x, F_y, F_z]` \[N\] at the gas velocity `gas` (the new
    /// one, after the gas step), with the coefficients and weights of the last
    /// [`Self::accumulate_at_slip`].
    pub fn drag(
        &self,
        weights: &InterpolationWeights3,
        gas: GasFields3,
        (vx, vy, vz): (&[f64], &[f64], &[f64]),
        out: &mut [[f64; 3]],
    ) {
        for (k, s) in weights.all().iter().enumerate() {
            let c = self.coefficient[k];
            out[k] = [
                c * (s.x_face.apply(gas.u) - vx[k]),
                c * (s.y_face.apply(gas.v) - vy[k]),
                c * (s.z_face.apply(gas.w) - vz[k]),
            ];
        }
    }
}
