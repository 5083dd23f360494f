//! Checks that a case describes a simulation that can run, before any work is done.
//!
//! Each refusal names the section, the key, the value and what is allowed.

use super::{AxialBoundary, Case, CaseError, FlightKind, InitialLayoutKind, RestingContactsKind};

/// Most particle steps per gas step (`time.particle_substeps`).
const MAX_PARTICLE_SUBSTEPS: u32 = 1000;

/// Largest displacement per step, as a fraction of d_p, that the once-per-step
/// collision detection tolerates (docs/model.md §5.3: v_max dt < 0.1 d_p).
pub const MAX_STEP_DISPLACEMENT: f64 = 0.1;
/// Densest packing of equal disks, pi / (2 sqrt 3) (hexagonal).
pub const HEXAGONAL_AREA_FRACTION: f64 = 0.906_899_682_117_108_9;
/// Largest area fraction offered for `initial = "random"`: random sequential
/// addition of disks jams at 0.547 (Feder 1980), and gets slow well before.
pub const RANDOM_AREA_FRACTION: f64 = 0.45;

fn invalid(
    section: &'static str,
    key: &'static str,
    value: impl ToString,
    allowed: impl Into<String>,
) -> CaseError {
    CaseError::Invalid {
        section,
        key,
        value: value.to_string(),
        allowed: allowed.into(),
    }
}

/// A finite, strictly positive number.
fn positive(section: &'static str, key: &'static str, value: f64) -> Result<(), CaseError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(invalid(section, key, value, "must be a finite number > 0"))
    }
}

/// A finite number >= 0.
fn non_negative(section: &'static str, key: &'static str, value: f64) -> Result<(), CaseError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(invalid(section, key, value, "must be a finite number >= 0"))
    }
}

fn finite(section: &'static str, key: &'static str, value: f64) -> Result<(), CaseError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(invalid(section, key, value, "must be a finite number"))
    }
}

/// A restitution coefficient in (0, 1].
fn restitution(key: &'static str, value: f64) -> Result<(), CaseError> {
    if value.is_finite() && value > 0.0 && value <= 1.0 {
        Ok(())
    } else {
        Err(invalid("particles", key, value, "must lie in (0, 1]"))
    }
}

/// A tangential restitution coefficient in [-1, 1].
fn tangential_restitution(key: &'static str, value: f64) -> Result<(), CaseError> {
    if value.is_finite() && (-1.0..=1.0).contains(&value) {
        Ok(())
    } else {
        Err(invalid("particles", key, value, "must lie in [-1, 1]"))
    }
}

/// Refuses a case that cannot run. Checks every section in turn.
pub fn validate(case: &Case) -> Result<(), CaseError> {
    check_pipe(case)?;
    check_gas(case)?;
    check_particles(case)?;
    check_grid(case)?;
    check_time(case)?;
    check_analysis(case)?;
    check_collisions_and_output(case)?;
    check_three_dimensions(case)
}

/// What the 3-D shapes (`pipe.shape = "square"` or `"round"`) run so far
/// (docs/model.md §10): the step of every coupling (two-way, one-way, the spheres or
/// the gas alone), the simplified or event-driven scheme with kick-drift flight (no
/// ballistic flight), side walls that slide with the spheres alone.
fn check_three_dimensions(case: &Case) -> Result<(), CaseError> {
    let shape = match case.pipe.shape {
        super::PipeShape::Slice => {
            if case.particles.rolling_resistance != 0.0 {
                return Err(invalid("particles", "rolling_resistance", case.particles.rolling_resistance, "is for the 3-D shapes (pipe.shape = \"square\" or \"round\"); the slice has none"));
            }
            if !case.particles.pour_region.is_empty() {
                return Err(invalid("particles", "pour_region", pieces_of(case.particles.pour_region.len()), "is for the 3-D shapes (pipe.shape = \"square\" or \"round\"); the slice pours into the whole pipe"));
            }
            if let Some(nz) = case.grid.nz {
                return Err(invalid("grid", "nz", nz, "is for the 3-D shapes (pipe.shape = \"square\" or \"round\"); the slice has no z"));
            }
            return Ok(());
        }
        super::PipeShape::Square => "square",
        super::PipeShape::Round => "round",
    };
    let not_yet = |what: &str| format!("{what} (pipe.shape = \"{shape}\" runs only that so far)");
    let nz = case.grid.nz.unwrap_or(case.grid.nx);
    if nz == 0 {
        return Err(invalid("grid", "nz", 0, "must be at least 1"));
    }
    let d = case.particles.diameter;
    let dz = case.pipe.width / nz as f64;
    if dz < d {
        return Err(invalid(
            "grid",
            "nz",
            nz,
            format!("cells would be {dz:.3e} m across z, smaller than a particle (d_p = {d} m)"),
        ));
    }
    let c = &case.collisions;
    if c.flight != FlightKind::KickDrift {
        return Err(invalid(
            "collisions",
            "flight",
            "\"ballistic\"",
            not_yet("must be \"kick-drift\""),
        ));
    }
    if case.particles.rolling_resistance != 0.0
        && c.resting_contacts != RestingContactsKind::ContactSolve
    {
        return Err(invalid(
            "particles",
            "rolling_resistance",
            case.particles.rolling_resistance,
            "acts in the contact solve's enduring contacts: set collisions.resting_contacts = \"contact-solve\", or 0",
        ));
    }
    check_pour_region(case)?;
    if !case.particles.pour_region.is_empty() {
        return Ok(()); // how many fit the region is known once it is measured (build)
    }
    let pipe = super::build::pipe3(case);
    let scattered = matches!(
        case.particles.initial,
        InitialLayoutKind::Random | InitialLayoutKind::Poured
    );
    let (fits, how) = if scattered {
        use crate::pipe3d::particles::RANDOM_VOLUME_FRACTION;
        let sphere = std::f64::consts::PI * d.powi(3) / 6.0;
        let fits = (RANDOM_VOLUME_FRACTION * pipe.volume() / sphere).floor() as usize;
        (
            fits,
            format!("placed at random (solids fraction {RANDOM_VOLUME_FRACTION})"),
        )
    } else {
        let fits = crate::pipe3d::particles::close_packed_capacity(&pipe, d);
        (fits, "as a close packing".to_string())
    };
    if case.particles.count > fits {
        return Err(invalid(
            "particles",
            "count",
            case.particles.count,
            format!("at most {fits} spheres fit the {shape} pipe {how}"),
        ));
    }
    Ok(())
}

/// `particles.pour_region`: only for a poured start; every piece with planes, every
/// point finite, every normal finite and not zero.
fn check_pour_region(case: &Case) -> Result<(), CaseError> {
    let pieces = &case.particles.pour_region;
    if pieces.is_empty() {
        return Ok(());
    }
    if case.particles.initial != InitialLayoutKind::Poured {
        return Err(invalid(
            "particles",
            "pour_region",
            pieces_of(pieces.len()),
            "needs particles.initial = \"poured\"",
        ));
    }
    for (i, piece) in pieces.iter().enumerate() {
        if piece.planes.is_empty() {
            return Err(invalid(
                "particles",
                "pour_region",
                format!("piece {} with no planes", i + 1),
                "every piece needs at least one plane",
            ));
        }
        for h in &piece.planes {
            let size = h.normal.iter().map(|v| v * v).sum::<f64>();
            let finite = h.point.iter().chain(&h.normal).all(|v| v.is_finite());
            if !finite || size == 0.0 {
                return Err(invalid(
                    "particles",
                    "pour_region",
                    format!(
                        "point {:?} normal {:?} (piece {})",
                        h.point,
                        h.normal,
                        i + 1
                    ),
                    "points and normals finite, normals not zero",
                ));
            }
        }
    }
    Ok(())
}

/// "1 piece", "2 pieces".
fn pieces_of(count: usize) -> String {
    format!("{count} piece{}", if count == 1 { "" } else { "s" })
}

fn check_pipe(case: &Case) -> Result<(), CaseError> {
    let p = &case.pipe;
    positive("pipe", "width", p.width)?;
    positive("pipe", "height", p.height)?;
    non_negative("pipe", "gravity", p.gravity)?;
    if !(0.0..=90.0).contains(&p.inclination) {
        return Err(invalid(
            "pipe",
            "inclination",
            p.inclination,
            "must lie in [0, 90] degrees from the vertical (0: vertical, 90: horizontal)",
        ));
    }
    finite("pipe", "wall_velocity", p.wall_velocity)?;
    if p.wall_velocity != 0.0 && case.gas_is_solved() {
        return Err(invalid(
            "pipe",
            "wall_velocity",
            p.wall_velocity,
            "moving walls are for particles alone (set gas.coupling = \"none\"), the gas has walls at rest",
        ));
    }
    if p.axial == AxialBoundary::Closed && case.gas_is_solved() {
        return Err(invalid(
            "pipe",
            "axial",
            "\"closed\"",
            "the gas solver needs a periodic pipe; a closed box is for particles alone (set gas.coupling = \"none\")",
        ));
    }
    Ok(())
}

fn check_gas(case: &Case) -> Result<(), CaseError> {
    let g = &case.gas;
    positive("gas", "density", g.density)?;
    positive("gas", "viscosity", g.viscosity)?;
    non_negative("gas", "bulk_viscosity", g.bulk_viscosity)?;
    finite("gas", "superficial_velocity", g.superficial_velocity)?;
    positive("gas", "pressure", g.pressure)?;
    finite("gas", "pressure_gradient", g.pressure_gradient)?;
    if !(g.tolerance.is_finite() && g.tolerance > 0.0 && g.tolerance <= 1e-3) {
        return Err(invalid(
            "gas",
            "tolerance",
            g.tolerance,
            "must lie in (0, 1e-3]",
        ));
    }
    if g.max_linear_iterations == 0 {
        return Err(invalid(
            "gas",
            "max_linear_iterations",
            0,
            "must be at least 1",
        ));
    }
    if g.max_iterations == 0 {
        return Err(invalid("gas", "max_iterations", 0, "must be at least 1"));
    }
    Ok(())
}

fn check_particles(case: &Case) -> Result<(), CaseError> {
    let p = &case.particles;
    positive("particles", "diameter", p.diameter)?;
    positive("particles", "density", p.density)?;
    restitution("restitution", p.restitution)?;
    restitution("wall_restitution", p.wall_restitution)?;
    non_negative("particles", "friction", p.friction)?;
    non_negative("particles", "wall_friction", p.wall_friction)?;
    tangential_restitution("tangential_restitution", p.tangential_restitution)?;
    tangential_restitution("wall_tangential_restitution", p.wall_tangential_restitution)?;
    non_negative("particles", "rolling_resistance", p.rolling_resistance)?;
    if !(p.min_voidage.is_finite() && (0.0..1.0).contains(&p.min_voidage)) {
        return Err(invalid(
            "particles",
            "min_voidage",
            p.min_voidage,
            "must lie in [0, 1)",
        ));
    }
    non_negative("particles", "initial_speed", p.initial_speed)?;
    if p.initial == InitialLayoutKind::Poured && case.pipe.gravity <= 0.0 {
        return Err(invalid(
            "particles",
            "initial",
            "\"poured\"",
            "needs pipe.gravity > 0 (the particles fall onto the floor)",
        ));
    }
    if p.diameter >= case.pipe.width || p.diameter >= case.pipe.height {
        return Err(invalid(
            "particles",
            "diameter",
            p.diameter,
            format!(
                "must be smaller than the pipe ({} m x {} m)",
                case.pipe.width, case.pipe.height
            ),
        ));
    }
    check_particles_fit(case)
}

/// More particles than fit: their disks' area against the densest reachable
/// fraction of the pipe's area for the chosen layout.
fn check_particles_fit(case: &Case) -> Result<(), CaseError> {
    if case.pipe.shape.solid().is_some() {
        return Ok(()); // the 3-D close packing is checked with the 3-D shapes
    }
    let p = &case.particles;
    let disk_area = std::f64::consts::PI * p.diameter * p.diameter / 4.0;
    let pipe_area = case.pipe.width * case.pipe.height;
    let (limit, layout) = match p.initial {
        InitialLayoutKind::PackedBottom => {
            (HEXAGONAL_AREA_FRACTION, "packed-bottom (hexagonal packing)")
        }
        InitialLayoutKind::Random => (RANDOM_AREA_FRACTION, "random (non-overlapping)"),
        InitialLayoutKind::Poured => (
            RANDOM_AREA_FRACTION,
            "poured (from random non-overlapping places)",
        ),
    };
    let most = (limit * pipe_area / disk_area).floor() as usize;
    if p.count > most {
        return Err(invalid(
            "particles",
            "count",
            p.count,
            format!(
                "at most {most} particles of {} m fit a {} m x {} m pipe with initial = {layout}",
                p.diameter, case.pipe.width, case.pipe.height
            ),
        ));
    }
    Ok(())
}

fn check_grid(case: &Case) -> Result<(), CaseError> {
    let g = &case.grid;
    if g.nx == 0 {
        return Err(invalid("grid", "nx", 0, "must be at least 1"));
    }
    if g.ny < 3 {
        return Err(invalid(
            "grid",
            "ny",
            g.ny,
            "must be at least 3 (periodic lines)",
        ));
    }
    let d = case.particles.diameter;
    let dx = case.pipe.width / g.nx as f64;
    let dy = case.pipe.height / g.ny as f64;
    if dx < d {
        return Err(invalid(
            "grid",
            "nx",
            g.nx,
            format!(
                "cells would be {dx:.3e} m wide, smaller than a particle (d_p = {d} m): nx <= {}",
                (case.pipe.width / d).floor()
            ),
        ));
    }
    if dy < d {
        return Err(invalid(
            "grid",
            "ny",
            g.ny,
            format!(
                "cells would be {dy:.3e} m tall, smaller than a particle (d_p = {d} m): ny <= {}",
                (case.pipe.height / d).floor()
            ),
        ));
    }
    Ok(())
}

/// The fastest speed a particle is expected to reach [m/s]: its initial speed, a free
/// fall over the pipe, and in the slice the interstitial gas speed in the densest bed.
/// A 3-D run measures its spheres' speed at every step instead and warns past
/// `run::three_d::WARN_STEP_DISPLACEMENT` (docs/lethe-slug.md, "Steps"): there the
/// densest bed's gas speed bounded the spheres three times too high.
fn reference_speed(case: &Case) -> f64 {
    let slice = case.pipe.shape.solid().is_none();
    let gas = if slice && case.gas.coupling != super::CouplingMode::None {
        case.gas.superficial_velocity.abs() / case.particles.min_voidage.max(0.1)
    } else {
        0.0
    };
    let p = &case.pipe;
    let drop = crate::pipe3d::geometry::longest_fall(p.height, p.width, p.up());
    let fall = (2.0 * p.gravity * drop).sqrt();
    case.particles.initial_speed.max(gas).max(fall)
}

fn check_time(case: &Case) -> Result<(), CaseError> {
    let t = &case.time;
    positive("time", "step", t.step)?;
    positive("time", "duration", t.duration)?;
    if t.step > t.duration {
        return Err(invalid(
            "time",
            "step",
            t.step,
            format!("must not exceed time.duration = {}", t.duration),
        ));
    }
    let speed = reference_speed(case);
    let d = case.particles.diameter;
    let largest = MAX_STEP_DISPLACEMENT * d / speed;
    if case.particles.count > 0 && t.step > largest {
        return Err(invalid(
            "time",
            "step",
            t.step,
            format!(
                "too large for the particles: at {speed:.3} m/s a particle would move more than \
                 {MAX_STEP_DISPLACEMENT} d_p per step; use step <= {largest:.3e} s"
            ),
        ));
    }
    if !(1..=MAX_PARTICLE_SUBSTEPS).contains(&t.particle_substeps) {
        return Err(invalid(
            "time",
            "particle_substeps",
            t.particle_substeps,
            format!("must be a whole number from 1 to {MAX_PARTICLE_SUBSTEPS}"),
        ));
    }
    // Gas: the interstitial speed must not cross a cell per gas step (Courant number <= 1).
    let gas_step = t.step * f64::from(t.particle_substeps);
    let dx = case.pipe.width / case.grid.nx as f64;
    let dy = case.pipe.height / case.grid.ny as f64;
    let gas_speed = case.gas.superficial_velocity.abs() / case.particles.min_voidage.max(0.1);
    let courant_step = dx.min(dy) / gas_speed.max(f64::MIN_POSITIVE);
    if case.gas_is_solved_with(case.particles.count) && gas_step > courant_step {
        let (key, value) = if t.particle_substeps > 1 {
            ("particle_substeps", t.particle_substeps.to_string())
        } else {
            ("step", t.step.to_string())
        };
        return Err(invalid(
            "time",
            key,
            value,
            format!(
                "too large for the gas: the gas step step * particle_substeps = {gas_step:.3e} s \
                 gives a Courant number above 1; the gas step must be <= {courant_step:.3e} s"
            ),
        ));
    }
    Ok(())
}

fn check_analysis(case: &Case) -> Result<(), CaseError> {
    let a = &case.analysis;
    if !(a.threshold.is_finite() && a.threshold > 0.0 && a.threshold <= 1.0) {
        return Err(invalid(
            "analysis",
            "threshold",
            a.threshold,
            "must lie in (0, 1]",
        ));
    }
    if let super::WindowStartCase::Time(t) = a.window_start {
        if !(t.is_finite() && t >= 0.0 && t < case.time.duration) {
            return Err(invalid(
                "analysis",
                "window_start",
                t,
                format!(
                    "must be \"auto\" or a time in [0, time.duration = {})",
                    case.time.duration
                ),
            ));
        }
    }
    Ok(())
}

/// `resting_contacts = "contact-solve"` runs with the kick-drift flight only (its
/// velocity solve sees the whole step's kick), in either scheme; `contact_sweeps`
/// bounds its work per step.
fn check_resting_contacts(case: &Case) -> Result<(), CaseError> {
    let c = &case.collisions;
    if c.resting_contacts != RestingContactsKind::ContactSolve {
        return Ok(());
    }
    if c.flight != FlightKind::KickDrift {
        return Err(invalid(
            "collisions",
            "resting_contacts",
            "\"contact-solve\"",
            "needs flight = \"kick-drift\" (or resting_contacts = \"impulses\")",
        ));
    }
    if c.contact_sweeps == 0 || c.contact_sweeps > 100_000 {
        return Err(invalid(
            "collisions",
            "contact_sweeps",
            c.contact_sweeps,
            "must be in [1, 100000]",
        ));
    }
    Ok(())
}

fn check_collisions_and_output(case: &Case) -> Result<(), CaseError> {
    non_negative("collisions", "contact_time", case.collisions.contact_time)?;
    if case.collisions.collision_passes == 0 {
        return Err(invalid(
            "collisions",
            "collision_passes",
            0,
            "must be at least 1",
        ));
    }
    check_resting_contacts(case)?;
    if case.collisions.max_events_per_particle == 0 {
        return Err(invalid(
            "collisions",
            "max_events_per_particle",
            0,
            "must be at least 1",
        ));
    }
    let o = &case.output;
    positive("output", "every", o.every)?;
    if o.every < case.time.step {
        return Err(invalid(
            "output",
            "every",
            o.every,
            format!("must be at least one time step ({} s)", case.time.step),
        ));
    }
    non_negative("output", "vtk_every", o.vtk_every)?;
    non_negative("output", "checkpoint_every", o.checkpoint_every)?;
    if o.dir.trim().is_empty() {
        return Err(invalid("output", "dir", "\"\"", "must name a folder"));
    }
    Ok(())
}
