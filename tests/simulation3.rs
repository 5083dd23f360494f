//! The coupled 3-D step (issue 16): the gas and the spheres exchange momentum equal and
//! opposite, and the spheres' momentum changes by exactly the forces and wall impulses
//! of the step.

use plugflow::coupling::drag::DragLaw;
use plugflow::gas::{Drive, GasProperties, SolverSettings};
use plugflow::grid3d::{Grid3, Shape};
use plugflow::particles::{Axial, ParticleProperties, Random};
use plugflow::pipe3d::{lattice, Pipe3, Settings3};
use plugflow::simulation3::{Coupling3, Setup3, Simulation3};

const DT: f64 = 1e-5;

fn setup(shape: Shape, height: f64, cells_along: usize) -> Setup3 {
    Setup3 {
        coupling: Coupling3::TwoWay,
        axial: Axial::Periodic,
        grid: Grid3::new(6, 6, cells_along, 0.06, height, shape).unwrap(),
        gas: GasProperties {
            gravity: 9.81,
            ..GasProperties::paper_air()
        },
        drive: Drive::SuperficialVelocity(2.9),
        solver: SolverSettings::default(),
        particles: ParticleProperties {
            friction: 0.3,
            wall_friction: 0.3,
            ..ParticleProperties::paper()
        },
        collisions: Settings3::default(),
        drag: DragLaw::ErgunWenYu,
        minimum_voidage: 0.4,
        initial_superficial_velocity: 2.9,
        particle_substeps: 1,
    }
}

/// A dense lattice block of spheres in the lower part of the pipe, moving at random.
fn block(shape: Shape, height: f64, count: usize) -> plugflow::pipe3d::Spheres {
    let pipe = Pipe3 {
        shape,
        width: 0.06,
        height,
        axial: Axial::Periodic,
    };
    let mut s = lattice(&pipe, 0.0031, 0.028, height, count);
    s.give_uniform_velocities(0.3, &mut Random::new(4));
    s
}

#[test]
fn the_gas_and_the_spheres_exchange_momentum_equal_and_opposite() {
    // The duct: every face the spheres' stencils reach is one the gas solves.
    let (height, count) = (0.18, 6000);
    let mut sim = Simulation3::new(
        &setup(Shape::Square, height, 9),
        block(Shape::Square, height, count),
    )
    .unwrap();
    for _ in 0..50 {
        let mass = ParticleProperties::paper().mass();
        let before = sim.spheres().momentum()[1];
        let (report, stats, budget) = sim.step(DT).unwrap();
        assert!(report.mass_residual < 1e-8, "{}", report.mass_residual);
        // Newton's third law through the coupling.
        let scale = budget.particle_gravity.abs();
        assert!(
            (budget.particle_drag + budget.gas.particles).abs() < 1e-12 * scale,
            "drag {} against {}",
            budget.particle_drag,
            budget.gas.particles
        );
        // The spheres: dP = (drag + pressure + weight) dt / m + the walls' impulses.
        let after = sim.spheres().momentum()[1];
        let forces =
            (budget.particle_drag + budget.particle_pressure + budget.particle_gravity) / mass;
        let expected = forces * DT + stats.side_wall_axial;
        assert!(
            (after - before - expected).abs() < 1e-12 * (forces * DT).abs().max(1e-9),
            "dP {} against {expected}",
            after - before
        );
    }
    // The gas carries the bed partly: the drag is a sizeable part of the weight.
    let (_, _, budget) = sim.step(DT).unwrap();
    assert!(
        budget.particle_drag > 0.05 * budget.particle_gravity.abs(),
        "{budget:?}"
    );
}

#[test]
fn the_round_pipe_couples_and_passes_the_wall_its_share() {
    // Cut cells: the part of the reaction that falls on faces outside the pipe's open
    // part goes to the wall, so the two sides differ by it only, and it is small.
    let (height, count) = (0.18, 5000);
    let mut sim = Simulation3::new(
        &setup(Shape::Round, height, 9),
        block(Shape::Round, height, count),
    )
    .unwrap();
    for _ in 0..30 {
        let (report, _, budget) = sim.step(DT).unwrap();
        assert!(report.mass_residual < 1e-8);
        let mismatch = (budget.particle_drag + budget.gas.particles).abs();
        assert!(
            mismatch < 0.05 * budget.particle_drag.abs(),
            "{mismatch} of {}",
            budget.particle_drag
        );
    }
    let pipe = *sim.pipe();
    let s = sim.spheres();
    assert!((0..s.len()).all(|k| pipe.holds(0.0015, s.x[k], s.z[k], 1e-12)));
}

#[test]
fn with_a_gas_step_of_ten_particle_steps_the_held_forces_follow_their_spheres() {
    // k = 10: the spheres take ten steps under the forces of one gas step. When the
    // collision step puts the storage in a new order between two gas steps, each
    // sphere's held acceleration must move with it: by id, the same before and after.
    let (height, count) = (0.18, 6000);
    let mut case = setup(Shape::Round, height, 9);
    case.particle_substeps = 10;
    let mut sim = Simulation3::new(&case, block(Shape::Round, height, count)).unwrap();
    let by_id = |sim: &Simulation3| -> Vec<[u64; 3]> {
        let slot = sim.spheres().slots_by_id();
        let [ax, ay, az] = sim.held_accelerations();
        slot.iter()
            .map(|&k| [ax[k], ay[k], az[k]].map(f64::to_bits))
            .collect()
    };
    let (mut checked, mut gas_steps) = (0, 0);
    for step in 0..400 {
        let before = by_id(&sim);
        let (_, stats, _) = sim.step(DT).unwrap();
        if step % 10 == 0 {
            gas_steps += 1; // new forces this step
            continue;
        }
        assert!(
            by_id(&sim) == before,
            "step {step}: a held force left its sphere"
        );
        checked += stats.reordered as u32;
    }
    assert!(
        checked > 0 && gas_steps == 40,
        "{checked} reorders between gas steps"
    );
}

#[test]
fn the_perturbation_pressure_on_gas_and_spheres_together_telescopes_along_the_axis() {
    // The spheres take p' on the solid part of each face's control volume, the gas on
    // the rest: summed over a periodic column the axial forces cancel, at the bed's top
    // and bottom included, so the pressure drop carries the weight exactly.
    let (height, count) = (0.18, 6000);
    for shape in [Shape::Square, Shape::Round] {
        let mut sim =
            Simulation3::new(&setup(shape, height, 9), block(shape, height, count)).unwrap();
        let volume = ParticleProperties::paper().volume();
        for _ in 0..20 {
            let (report, _, budget) = sim.step(DT).unwrap();
            let on_spheres = budget.particle_pressure
                - sim.spheres().len() as f64 * volume * report.driving_gradient;
            let on_gas = budget.gas.pressure_voidage;
            // p' is a sizeable force on each phase: the bed's ends hold a pressure jump.
            assert!(
                on_gas.abs() > 0.01 * budget.particle_gravity.abs(),
                "{shape:?}: p' on the gas {on_gas}, weight {}",
                budget.particle_gravity
            );
            assert!(
                (on_spheres + on_gas).abs() < 1e-10 * on_gas.abs(),
                "{shape:?}: p' on the spheres {on_spheres}, on the gas {on_gas}"
            );
        }
    }
}

#[test]
fn a_simulation_restored_from_its_saved_state_goes_on_bit_for_bit() {
    // k = 3 and a checkpoint between two gas steps: the held forces, the gas's
    // extrapolation history, the neighbour list and the last-collision times all
    // carry over. The dense bed's collisions are chaotic: one lost bit would show.
    let (height, count) = (0.18, 6000);
    let mut case = setup(Shape::Round, height, 9);
    case.particle_substeps = 3;
    let start = block(Shape::Round, height, count);
    let mut straight = Simulation3::new(&case, start.clone()).unwrap();
    let mut stopped = Simulation3::new(&case, start).unwrap();
    for _ in 0..200 {
        straight.step(DT).unwrap();
        stopped.step(DT).unwrap();
    }
    let bytes = plugflow::output::binary::to_bytes(&stopped.state()).unwrap();
    drop(stopped);
    let saved = plugflow::output::binary::from_bytes(&bytes).unwrap();
    let mut resumed = Simulation3::restore(&case, saved).unwrap();
    let mut reorders = 0;
    for _ in 0..300 {
        let (a, sa, _) = straight.step(DT).unwrap();
        let (b, _, _) = resumed.step(DT).unwrap();
        assert_eq!(a.driving_gradient.to_bits(), b.driving_gradient.to_bits());
        reorders += sa.reordered as u32;
    }
    assert!(reorders > 0, "the storage was reordered after the restore");
    assert!(
        straight.state() == resumed.state(),
        "the two runs part after the restore"
    );
    // A state of another grid is refused, naming what does not fit.
    let other = setup(Shape::Round, height, 12);
    let err = Simulation3::restore(&other, resumed.state()).err().unwrap();
    assert!(
        err.to_string()
            .contains("u has 378 values, the case needs 504"),
        "{err}"
    );
}

#[test]
fn the_mean_voidage_of_a_periodic_pipe_is_fixed_by_its_spheres() {
    // To round-off: the voidage splits each sphere's volume exactly over open cells.
    // <eps v>/<eps> (Lethe's held gas velocity) is then U_g / (1 - N V_p / V): the
    // superficial drive holds it too (summary.json's `gas_interstitial_velocity`).
    let (height, count) = (0.18, 5000);
    for shape in [Shape::Square, Shape::Round] {
        let mut sim =
            Simulation3::new(&setup(shape, height, 9), block(shape, height, count)).unwrap();
        let solids = count as f64 * ParticleProperties::paper().volume() / sim.pipe().volume();
        for _ in 0..20 {
            sim.step(DT).unwrap();
            let mean = sim.gas_solver().mean_face_voidage();
            assert!(
                (mean - (1.0 - solids)).abs() < 1e-12 * (1.0 - solids),
                "{shape:?}: <eps> {mean} against 1 - {solids}"
            );
        }
    }
}
