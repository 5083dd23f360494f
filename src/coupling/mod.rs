//! Gas-particle coupling: voidage, interpolation between particles and the staggered
//! grid, and the interphase momentum exchange (SPEC §3.2, §3.4).
//!
//! The kernels take plain slices (particle positions `x`, `y`, velocities) and the
//! [`Grid`](crate::grid::Grid), so they depend on neither the particle store nor the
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
pub mod interpolation;
pub mod voidage;

use thiserror::Error;

/// Errors raised when the coupling is set up with values it cannot handle.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum CouplingError {
    /// The area split assumes a disk touches at most 2 x 2 cells.
    #[error(
        "particle diameter {diameter} m is larger than a cell ({dx} m x {dy} m); \
         the area-split voidage needs cells at least one diameter wide and high"
    )]
    ParticleLargerThanCell { diameter: f64, dx: f64, dy: f64 },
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
