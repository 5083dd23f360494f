//! A disordered bed made by pouring in 3-D (`particles.initial = "poured"`): the
//! spheres start at rest at random, non-overlapping places in the pipe
//! ([`super::particles::random`]), fall under the case's gravity onto the floor at
//! `y = 0` (the pipe closed for the pour, whatever the run's axis; a horizontal pipe,
//! where they fall onto the wall, keeps its axis) and settle with the
//! contact solve ([`super::resting`]) and the case's friction until at rest. The pour
//! is not part of the run's simulated time and is reproducible from the seed; as the
//! slice's (`collisions/pour.rs`), with rest judged by speed.
//!
//! With `particles.pour_region`, the spheres start instead in that region, dense:
//! placed small at random and grown to their size ([`grown_in`]), then settled so.

use super::geometry::{longest_fall, Pipe3};
use super::neighbours::NeighbourList;
use super::particles::{random_in, Spheres};
use super::region::Region;
use super::resting::ContactSolver3;
use super::stepper::{Forcing3, Settings3, Stepper3};
use crate::particles::{Axial, ParticleProperties, Random, NEVER_COLLIDED};

/// Longest pour \[s\]: a bed still moving then is stopped where it is.
pub const LONGEST_POUR: f64 = 5.0;
/// At rest: the mean speed below this times `sqrt(g d_p)`.
pub const AT_REST: f64 = 0.01;

/// What the pour took.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PourReport3 {
    /// Time step of the pour \[s\].
    pub time_step: f64,
    /// Pour time until the bed rested (or [`LONGEST_POUR`]) \[s\].
    pub time: f64,
    /// Steps of the pour.
    pub steps: u64,
    /// Mean speed when it stopped [m/s].
    pub mean_speed: f64,
    /// Whether the bed came to rest (else it was stopped at [`LONGEST_POUR`]).
    pub rested: bool,
}

/// Pours `spheres` (at rest at their start) onto the floor of `pipe` under `gravity`
/// [m/s^2] with the case's collision `settings` (the contact solve imposed). The time
/// step is the largest that keeps the fastest fall, from the top of the pipe, below a
/// tenth of a diameter per step, `0.1 d_p / sqrt(2 g H)`, and never below
/// `run_time_step`. Velocities, spins and collision times are cleared at the end.
pub fn pour(
    spheres: &mut Spheres,
    properties: ParticleProperties,
    pipe: Pipe3,
    settings: Settings3,
    gravity: [f64; 3],
    run_time_step: f64,
) -> PourReport3 {
    let g = (gravity[0] * gravity[0] + gravity[1] * gravity[1] + gravity[2] * gravity[2]).sqrt();
    // A floor to fall onto where gravity has a part along the axis; across a
    // horizontal pipe the spheres fall onto its wall and the axis stays as it is.
    let closed = if gravity[1] != 0.0 {
        Pipe3 {
            axial: Axial::Closed,
            ..pipe
        }
    } else {
        pipe
    };
    let settings = Settings3 {
        contact_solve: true,
        wall_velocity: 0.0, // poured between walls at rest; the run slides them
        up: if g > 0.0 {
            gravity.map(|a| -a / g)
        } else {
            settings.up
        },
        ..settings
    };
    let d = properties.diameter;
    let drop = longest_fall(pipe.height, pipe.width, settings.up);
    let dt = (0.1 * d / (2.0 * g * drop).sqrt()).max(run_time_step);
    let rest = AT_REST * (g * d).sqrt();
    let mut stepper = Stepper3::new(closed, properties, settings);
    let (mut time, mut steps) = (0.0, 0u64);
    let mut speed = f64::INFINITY;
    // The fall first: no bed is at rest before its top sphere can have landed.
    let fall = (2.0 * drop / g).sqrt();
    while time < LONGEST_POUR {
        stepper.step(spheres, Forcing3::Uniform(gravity), dt, time);
        time += dt;
        steps += 1;
        if time > fall && steps.is_multiple_of(10) {
            speed = mean_speed(spheres);
            if speed < rest {
                break;
            }
        }
    }
    for k in 0..spheres.len() {
        (spheres.vx[k], spheres.vy[k], spheres.vz[k]) = (0.0, 0.0, 0.0);
        (spheres.wx[k], spheres.wy[k], spheres.wz[k]) = (0.0, 0.0, 0.0);
        spheres.last_collision[k] = NEVER_COLLIDED;
    }
    PourReport3 {
        time_step: dt,
        time,
        steps,
        mean_speed: speed,
        rested: speed < rest,
    }
}

/// Most of a region's volume open to centres that a start grown in it may fill
/// ([`grown_in`]): below the random close packing of spheres, about 0.64.
pub const GROWN_FRACTION: f64 = 0.6;
/// The solids fraction of the region at which [`grown_in`] places its small spheres.
pub const PLACED_FRACTION: f64 = 0.25;
/// Growth per stage of [`grown_in`], in diameters.
pub const GROWTH: f64 = 0.01;

/// Why a grown start could not be made.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GrowError {
    /// The region is too small: it takes at most this many spheres.
    TooFew(usize),
    /// The random placement found no room for them all.
    NoRoom,
}

/// `count` spheres of `diameter` in `region` of `pipe`, dense and without overlaps:
/// placed at random (random sequential addition) at a diameter `d_0` small enough for
/// a solids fraction of [`PLACED_FRACTION`] of the region's volume in the pipe
/// (estimated by sampling, [`Region::volume`]), then grown to `diameter` by steps of
/// [`GROWTH`] diameters, each followed by the contact solve's position correction
/// (pairs pushed apart along their line of centres, centres kept inside the walls), as
/// a Lubachevsky-Stillinger packing without its dynamics. Spheres pushed out of the
/// region stay where pushed. At rest, for [`pour`] to settle.
pub fn grown_in(
    pipe: &Pipe3,
    region: &Region,
    diameter: f64,
    count: usize,
    random: &mut Random,
) -> Result<Spheres, GrowError> {
    let d = diameter;
    let open = region.volume(pipe, 200_000, random);
    let sphere = std::f64::consts::PI * d * d * d / 6.0;
    let most = (GROWN_FRACTION * open / sphere).floor() as usize;
    if count > most {
        return Err(GrowError::TooFew(most));
    }
    let fraction = count as f64 * sphere / open;
    let d0 = d * (PLACED_FRACTION / fraction).cbrt().min(1.0);
    let mut spheres = random_in(pipe, region, d0, count, random).ok_or(GrowError::NoRoom)?;
    let stages = ((d - d0) / (GROWTH * d)).ceil() as usize;
    let (mut list, mut solver) = (NeighbourList::default(), ContactSolver3::default());
    for stage in 1..=stages {
        let grown = d0 + (d - d0) * stage as f64 / stages as f64;
        list.build(pipe, &spheres, grown, 0.1);
        solver.correct_positions(&mut spheres, pipe, &list, (grown, [0.0, 1.0, 0.0]), 50, &[]);
    }
    Ok(spheres)
}

/// Mean speed of the spheres [m/s].
pub fn mean_speed(s: &Spheres) -> f64 {
    let sum: f64 = (0..s.len())
        .map(|k| {
            let v = s.velocity(k);
            (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
        })
        .sum();
    sum / s.len().max(1) as f64
}
