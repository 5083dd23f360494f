//! Gas-particle coupling: voidage, interpolation between particles and the staggered
//! grid, and the interphase momentum exchange (docs/model.md §4.1, §4.2).
//!
//! The kernels take plain slices (particle positions `x`, `y`, velocities) and the
//! [`Grid`], so they depend on neither the particle store nor the
//! gas solver. One set of interpolation weights per particle serves both directions
//! (gas to particle and particle to gas), which makes the exchange obey Newton's third
//! law to round-off (see [`exchange`]).
//!
//! The drag law ([`drag`]) gives beta for each particle.
//!
//! Order within a time step: [`voidage::VoidageCalculator::update`] (cell voidage),
//! [`interpolation::InterpolationWeights::update`] (weights), drag law (coefficient
//! `c_k` per particle), [`exchange::MomentumExchange::accumulate`] (face sums for the gas
//! solver) and [`exchange::particle_drag`] (force on each particle).

pub mod drag;
pub mod exchange;
pub mod exchange3d;
pub mod interpolation;
pub mod interpolation3d;
pub mod voidage;
pub mod voidage3d;

use thiserror::Error;

use crate::grid::Grid;

/// `y` wrapped into `[0, H)`, as [`Grid::wrap_y`] but without its `rem_euclid` (a
/// division) for the positions already inside, which is nearly all of them.
#[inline]
pub(crate) fn wrap_axial(grid: &Grid, y: f64) -> f64 {
    if (0.0..grid.height).contains(&y) {
        y
    } else {
        grid.wrap_y(y)
    }
}

/// A particle diameter must be a positive number.
pub(crate) fn check_diameter(diameter: f64) -> Result<(), CouplingError> {
    if diameter.is_nan() || diameter <= 0.0 {
        return Err(CouplingError::OutOfRange {
            name: "particle diameter",
            value: diameter,
            expected: "> 0 m",
        });
    }
    Ok(())
}

/// The minimum voidage eps_m must lie in `[0, 1)`.
pub(crate) fn check_minimum_voidage(minimum: f64) -> Result<(), CouplingError> {
    if !(0.0..1.0).contains(&minimum) {
        return Err(CouplingError::OutOfRange {
            name: "minimum voidage",
            value: minimum,
            expected: "0 <= eps_m < 1",
        });
    }
    Ok(())
}

/// [`wrap_axial`] on the 3-D grid.
#[inline]
pub(crate) fn wrap_axial3(grid: &crate::grid3d::Grid3, y: f64) -> f64 {
    if (0.0..grid.height).contains(&y) {
        y
    } else {
        grid.wrap_y(y)
    }
}

/// `floor(s)` as an integer, for finite `|s| < 2^52`: a truncating cast, one less for
/// negative non-integers. `f64::floor` is a library call on the x86-64 baseline (no
/// SSE4.1), and the stencils and the area split take several per particle.
#[inline]
pub(crate) fn floor_index(s: f64) -> isize {
    let n = s as isize;
    if (n as f64) > s {
        n - 1
    } else {
        n
    }
}

/// A grid index or count as `f64`, through `isize`: one conversion instruction on
/// x86-64, where `usize as f64` takes five (no unsigned conversion before AVX-512).
/// Exact for any index below 2^53.
#[inline]
pub(crate) fn index_to_f64(i: usize) -> f64 {
    i as isize as f64
}

/// Row or column `n` wrapped into `0..count`, as `n.rem_euclid(count)` but without
/// the integer division for the `n` already inside.
#[inline]
pub(crate) fn periodic_index(n: isize, count: usize) -> usize {
    if (0..count as isize).contains(&n) {
        n as usize
    } else {
        n.rem_euclid(count as isize) as usize
    }
}

/// Errors raised when the coupling is set up with values it cannot handle.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum CouplingError {
    /// The area split assumes a disk touches at most 2 x 2 cells.
    #[error(
        "particle diameter {diameter} m is larger than a cell ({dx} m x {dy} m); \
         the area-split voidage needs cells at least one diameter wide and high"
    )]
    ParticleLargerThanCell { diameter: f64, dx: f64, dy: f64 },
    /// The 3-D volume split assumes a sphere touches at most 2 x 2 x 2 cells.
    #[error(
        "particle diameter {diameter} m is larger than a cell ({dx} m x {dz} m x {dy} m); \
         the 3-D volume-split voidage needs cells at least one diameter in each direction"
    )]
    SphereLargerThanCell {
        diameter: f64,
        dx: f64,
        dz: f64,
        dy: f64,
    },
    /// A physical parameter outside its valid range.
    #[error("{name} = {value} is out of range: expected {expected}")]
    OutOfRange {
        name: &'static str,
        value: f64,
        expected: &'static str,
    },
    /// A model name in a case file that is not one of the known ones.
    #[error("unknown {family} '{found}'; valid names: {valid}")]
    UnknownModel {
        family: &'static str,
        found: String,
        valid: &'static str,
    },
}
