//! Turns a checked case into the physics' own set-up structs.

use super::{
    AxialBoundary, Case, CouplingMode, DriveKind, FlightKind, InitialLayoutKind,
    RestingContactsKind, SchemeKind, VoidageKind, VoidageMapKind,
};
use crate::collisions::{CollisionScheme, CollisionSettings, Flight, RestingContacts};
use crate::coupling::drag::DragLaw;
use crate::coupling::voidage::{VoidageMap, VoidageScheme, VoidageSettings};
use crate::gas::{Drive, GasProperties, SolverSettings};
use crate::grid::Grid;
use crate::particles::{Axial, Container, InitialLayout, ParticleProperties};
use crate::simulation::{CouplingSetup, GasSetup, ParticleSetup, SimulationSetup};

/// The simulation set-up of a (validated) case.
pub fn setup(case: &Case) -> SimulationSetup {
    let count = case.particles.count;
    let grid = Grid::new(
        case.grid.nx,
        case.grid.ny,
        case.pipe.width,
        case.pipe.height,
        case.particles.diameter,
    );
    let gas = case.gas_is_solved().then(|| gas_setup(case));
    let particles = (count > 0).then(|| particle_setup(case));
    let coupling =
        (count > 0 && case.gas.coupling != CouplingMode::None).then(|| coupling_setup(case));
    let (axial_gravity, cross_gravity) = case.pipe.gravity_components();
    SimulationSetup {
        grid,
        time_step: case.time.step,
        particle_substeps: case.time.particle_substeps,
        gravity: axial_gravity,
        cross_gravity,
        gas,
        particles,
        coupling,
    }
}

fn gas_setup(case: &Case) -> GasSetup {
    let (axial_gravity, cross_gravity) = case.pipe.gravity_components();
    let g = &case.gas;
    let drive = match g.drive {
        DriveKind::SuperficialVelocity => Drive::SuperficialVelocity(g.superficial_velocity),
        DriveKind::MixtureFlux => Drive::MixtureFlux(g.superficial_velocity),
        DriveKind::PressureGradient => Drive::PressureGradient(g.pressure_gradient),
    };
    GasSetup {
        properties: GasProperties {
            density: g.density,
            viscosity: g.viscosity,
            bulk_viscosity: g.bulk_viscosity,
            gravity: axial_gravity,
            cross_gravity,
        },
        drive,
        settings: SolverSettings {
            tolerance: g.tolerance,
            max_outer_iterations: g.max_iterations,
            max_linear_iterations: g.max_linear_iterations,
        },
        initial_superficial_velocity: g.superficial_velocity,
    }
}

fn particle_setup(case: &Case) -> ParticleSetup {
    let p = &case.particles;
    let c = &case.collisions;
    ParticleSetup {
        properties: ParticleProperties {
            diameter: p.diameter,
            density: p.density,
            restitution: p.restitution,
            wall_restitution: p.wall_restitution,
            friction: p.friction,
            tangential_restitution: p.tangential_restitution,
            wall_friction: p.wall_friction,
            wall_tangential_restitution: p.wall_tangential_restitution,
        },
        container: Container {
            width: case.pipe.width,
            height: case.pipe.height,
            axial: match case.pipe.axial {
                AxialBoundary::Periodic => Axial::Periodic,
                AxialBoundary::Closed => Axial::Closed,
            },
        },
        collisions: CollisionSettings {
            scheme: match c.scheme {
                SchemeKind::Simplified => CollisionScheme::Simplified,
                SchemeKind::EventDriven => CollisionScheme::EventDriven,
            },
            flight: match c.flight {
                FlightKind::KickDrift => Flight::KickDrift,
                FlightKind::Ballistic => Flight::Ballistic,
            },
            contact_time: c.contact_time,
            max_events_per_particle: c.max_events_per_particle,
            separate_overlaps: c.separate_overlaps,
            collision_passes: c.collision_passes,
            resting_contacts: match c.resting_contacts {
                RestingContactsKind::Impulses => RestingContacts::Impulses,
                RestingContactsKind::ContactSolve => RestingContacts::ContactSolve,
            },
            contact_sweeps: c.contact_sweeps,
            sleep: c.sleep,
        },
        count: p.count,
        layout: match p.initial {
            InitialLayoutKind::PackedBottom => InitialLayout::PackedBottom,
            InitialLayoutKind::Random => InitialLayout::Random,
            InitialLayoutKind::Poured => InitialLayout::Poured,
        },
        initial_speed: p.initial_speed,
        seed: p.seed,
        wall_velocity: case.pipe.wall_velocity,
    }
}

fn coupling_setup(case: &Case) -> CouplingSetup {
    let c = &case.coupling;
    CouplingSetup {
        voidage: VoidageSettings {
            scheme: match c.voidage {
                VoidageKind::AreaSplit => VoidageScheme::AreaSplit,
                VoidageKind::CentreCount => VoidageScheme::CentreCount,
            },
            map: match c.voidage_map {
                VoidageMapKind::Hoomans => VoidageMap::Hoomans,
                VoidageMapKind::AsPrinted => VoidageMap::AsPrinted,
                VoidageMapKind::Slab => VoidageMap::Slab,
            },
            minimum_voidage: case.particles.min_voidage,
        },
        drag: match c.drag {
            super::DragKind::ErgunWenYu => DragLaw::ErgunWenYu,
            super::DragKind::HuilinGidaspow => DragLaw::HuilinGidaspow,
            super::DragKind::DiFelice => DragLaw::DiFelice,
        },
        two_way: case.gas.coupling == CouplingMode::TwoWay,
        gas_density: case.gas.density,
        gas_viscosity: case.gas.viscosity,
    }
}

/// The 3-D pipe of a case with `pipe.shape = "square"` or `"round"` (the slice's case
/// gives the square duct of its width).
pub fn pipe3(case: &Case) -> crate::pipe3d::Pipe3 {
    crate::pipe3d::Pipe3 {
        shape: case
            .pipe
            .shape
            .solid()
            .unwrap_or(crate::pipe3d::Shape::Square),
        width: case.pipe.width,
        height: case.pipe.height,
        axial: match case.pipe.axial {
            AxialBoundary::Periodic => Axial::Periodic,
            AxialBoundary::Closed => Axial::Closed,
        },
    }
}

/// The coupled 3-D set-up of a checked 3-D case, and its spheres' start (a close
/// packing from the bottom, or placed at random; velocity components uniform in
/// `+-initial_speed`).
pub fn setup3(
    case: &Case,
) -> Result<(crate::simulation3::Setup3, crate::pipe3d::Spheres), super::CaseError> {
    let setup = simulation_setup3(case)?;
    let spheres = initial_spheres3(case, &setup)?;
    Ok((setup, spheres))
}

/// The coupled 3-D set-up of a checked 3-D case without its spheres: what a restored
/// run needs (a poured start takes minutes to make, and a checkpoint holds the spheres).
pub fn simulation_setup3(case: &Case) -> Result<crate::simulation3::Setup3, super::CaseError> {
    let pipe = pipe3(case);
    let grid = crate::grid3d::Grid3::new(
        case.grid.nx,
        case.grid.nz.unwrap_or(case.grid.nx),
        case.grid.ny,
        case.pipe.width,
        case.pipe.height,
        pipe.shape,
    )
    .map_err(|e| super::CaseError::Parse(format!("[grid]: {e}")))?;
    let gas = gas_setup(case);
    let particles = particle_setup(case);
    let coupling = coupling_setup(case);
    let setup = crate::simulation3::Setup3 {
        coupling: match case.gas.coupling {
            CouplingMode::TwoWay => crate::simulation3::Coupling3::TwoWay,
            CouplingMode::OneWay => crate::simulation3::Coupling3::OneWay,
            CouplingMode::None if case.particles.count == 0 => {
                crate::simulation3::Coupling3::TwoWay // the gas alone
            }
            CouplingMode::None => crate::simulation3::Coupling3::ParticlesAlone,
        },
        axial: pipe.axial,
        grid,
        gas: gas.properties,
        drive: gas.drive,
        solver: gas.settings,
        particles: particles.properties,
        collisions: crate::pipe3d::Settings3 {
            scheme: match case.collisions.scheme {
                SchemeKind::Simplified => CollisionScheme::Simplified,
                SchemeKind::EventDriven => CollisionScheme::EventDriven,
            },
            max_events_per_particle: case.collisions.max_events_per_particle,
            collision_passes: case.collisions.collision_passes,
            contact_time: case.collisions.contact_time,
            separate_overlaps: case.collisions.separate_overlaps,
            contact_solve: case.collisions.resting_contacts
                == super::RestingContactsKind::ContactSolve,
            contact_sweeps: case.collisions.contact_sweeps,
            sleep: case.collisions.sleep,
            rolling_resistance: case.particles.rolling_resistance,
            up: case.pipe.up(),
            wall_velocity: case.pipe.wall_velocity,
            ..crate::pipe3d::Settings3::default()
        },
        drag: coupling.drag,
        minimum_voidage: case.particles.min_voidage,
        initial_superficial_velocity: gas.initial_superficial_velocity,
        particle_substeps: case.time.particle_substeps,
    };
    Ok(setup)
}

/// The spheres' start of a 3-D case on its set-up: packed, at random, or poured
/// (into `particles.pour_region` when it has one).
fn initial_spheres3(
    case: &Case,
    setup: &crate::simulation3::Setup3,
) -> Result<crate::pipe3d::Spheres, super::CaseError> {
    let pipe = pipe3(case);
    let (d, count) = (case.particles.diameter, case.particles.count);
    let mut random = crate::particles::Random::new(case.particles.seed);
    let region = pour_region(case);
    let spheres = match case.particles.initial {
        InitialLayoutKind::Poured if !region.is_everywhere() => {
            use crate::pipe3d::pour::{grown_in, GrowError};
            match grown_in(&pipe, &region, d, count, &mut random) {
                Ok(spheres) => Some(spheres),
                Err(GrowError::NoRoom) => None,
                Err(GrowError::TooFew(most)) => {
                    return Err(super::CaseError::Invalid {
                        section: "particles",
                        key: "count",
                        value: count.to_string(),
                        allowed: format!(
                            "at most {most} spheres fit particles.pour_region (a solids fraction of {} of its volume)",
                            crate::pipe3d::pour::GROWN_FRACTION
                        ),
                    });
                }
            }
        }
        InitialLayoutKind::Random | InitialLayoutKind::Poured => {
            crate::pipe3d::particles::random(&pipe, d, count, &mut random)
        }
        _ => crate::pipe3d::particles::close_packed(&pipe, d, count),
    };
    let Some(mut spheres) = spheres else {
        return Err(super::CaseError::Invalid {
            section: "particles",
            key: "count",
            value: count.to_string(),
            allowed: "fewer: the random start found no room for them all".into(),
        });
    };
    if case.particles.initial == InitialLayoutKind::Poured {
        let gravity = [-setup.gas.cross_gravity, -setup.gas.gravity, 0.0];
        crate::pipe3d::pour::pour(
            &mut spheres,
            setup.particles,
            pipe,
            setup.collisions,
            gravity,
            case.time.step,
        );
    }
    let speed = case.particles.initial_speed;
    if speed > 0.0 {
        spheres.give_uniform_velocities(speed, &mut random);
    }
    Ok(spheres)
}

/// `particles.pour_region` as a [`crate::pipe3d::region::Region`].
pub fn pour_region(case: &Case) -> crate::pipe3d::region::Region {
    let pieces: Vec<Vec<([f64; 3], [f64; 3])>> = (case.particles.pour_region.iter())
        .map(|piece| piece.planes.iter().map(|h| (h.point, h.normal)).collect())
        .collect();
    crate::pipe3d::region::Region::new(&pieces)
}
