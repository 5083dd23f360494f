//! Gas phase: volume-averaged incompressible Navier-Stokes (SPEC §3.1, model A) on the
//! staggered periodic grid of [`crate::grid`], solved with SIMPLER (Patankar 1980).
//!
//! - [`assembly`]: finite-volume coefficients (power-law convection, half-cell no-slip walls).
//! - [`linear`]: TDMA, cyclic TDMA and the block-corrected line solver.
//! - [`solver`]: the SIMPLER step and the drives of the periodic pipe (SPEC §3.3).
//! - [`state`]: properties, drive, state (checkpoint), particle source, report, errors.

pub mod assembly;
pub mod linear;
pub mod solver;
pub mod state;

pub use solver::{AxialForces, GasSolver};
pub use state::{
    Drive, GasError, GasProperties, GasState, GasStepReport, ParticleSource, SolverSettings,
};
