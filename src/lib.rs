//! plugflow: a hard-sphere CFD-DEM simulator of gas-solid flow.
//!
//! The physics layers (`grid`, `gas`, `particles`, `collisions`, `coupling`,
//! `analysis`) never touch files, TOML or the terminal; `case` turns a case file into
//! checked parameters, `output` writes results, `simulation` runs one time step as a
//! short list of named stages. See ARCHITECTURE.md.

pub mod analysis;
pub mod case;
pub mod collisions;
pub mod coupling;
pub mod gas;
pub mod gas3d;
pub mod grid;
pub mod grid3d;
pub mod output;
pub mod paper;
pub mod parallel;
pub mod particles;
pub mod periodic;
pub mod pipe3d;
pub mod radix;
pub mod run;
pub mod simulation;
pub mod simulation3;
pub mod sweep;
