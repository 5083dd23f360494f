//! The contact solve in 3-D (issue 16, "the contact solve"; the slice's in
//! `collisions/resting.rs`): a bed of frictional spheres poured at random into a
//! closed pipe comes to rest, its floor and walls then carry its weight, every
//! impulse is accounted for, and a stepper restored from its state goes on bit for bit.

use plugflow::particles::{Axial, ParticleProperties, Random};
use plugflow::pipe3d::{lattice, Forcing3, Pipe3, Settings3, Shape, Spheres, Stats3, Stepper3};

const DT: f64 = 1e-5;

fn rough(mu: f64) -> ParticleProperties {
    ParticleProperties {
        restitution: 0.5,
        wall_restitution: 0.5,
        friction: mu,
        wall_friction: mu,
        tangential_restitution: 0.33,
        wall_tangential_restitution: 0.33,
        ..ParticleProperties::paper()
    }
}

fn solved() -> Settings3 {
    Settings3 {
        contact_solve: true,
        ..Settings3::default()
    }
}

/// 200 spheres of 3 mm on a lattice of 3.6 mm from the floor of a closed pipe 2 cm
/// wide (eight layers), moving at random (+-0.2 m/s).
fn bed(shape: Shape) -> (Pipe3, Spheres) {
    let pipe = Pipe3 {
        shape,
        width: 0.02,
        height: 0.06,
        axial: Axial::Closed,
    };
    let reach = 0.5 * pipe.width - 0.0018;
    let mut s = lattice(&pipe, 0.0036, reach, pipe.height, 200);
    s.give_uniform_velocities(0.2, &mut Random::new(5));
    (pipe, s)
}

/// What a window of steps added up to.
#[derive(Default)]
struct Window {
    steps: usize,
    floor: f64,
    side: f64,
    sweeps: u64,
}

/// Steps `steps`, checking each step's axial momentum balance `dP = N a_y dt + floor
/// + side walls` (per unit mass) to round-off.
fn run(stepper: &mut Stepper3, s: &mut Spheres, g: [f64; 3], steps: usize) -> Window {
    let mut window = Window::default();
    let n = s.len() as f64;
    for _ in 0..steps {
        let before = s.momentum()[1];
        let stats: Stats3 = stepper.step(s, Forcing3::Uniform(g), DT, 0.0);
        let expected = n * g[1] * DT + stats.floor_axial + stats.side_wall_axial;
        let dp = s.momentum()[1] - before;
        assert!(
            (dp - expected).abs() < 1e-9 * n * 9.81 * DT,
            "dP {dp} against {expected}"
        );
        window.steps += 1;
        window.floor += stats.floor_axial;
        window.side += stats.side_wall_axial;
        window.sweeps += stats.contact_sweeps;
    }
    window
}

/// Mean speed [m/s].
fn mean_speed(s: &Spheres) -> f64 {
    let sum: f64 = (0..s.len())
        .map(|k| {
            let v = s.velocity(k);
            (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
        })
        .sum();
    sum / s.len() as f64
}

/// About a minute in release (35 000 steps of two beds): with the long validations
/// (`scripts/test.sh -- --ignored`, run by CI).
#[test]
#[ignore]
fn a_frictional_bed_comes_to_rest_and_its_floor_and_walls_carry_its_weight() {
    for (shape, degrees) in [(Shape::Round, 0.0f64), (Shape::Square, 30.0)] {
        let (pipe, mut s) = bed(shape);
        let mut stepper = Stepper3::new(pipe, rough(0.5), solved());
        let theta = degrees.to_radians();
        let g = [-9.81 * theta.sin(), -9.81 * theta.cos(), 0.0];
        run(&mut stepper, &mut s, g, 30_000);
        let p0 = s.momentum()[1];
        let w = run(&mut stepper, &mut s, g, 5_000);
        let weight = -(s.len() as f64) * g[1] * (w.steps as f64 * DT);
        let dp = s.momentum()[1] - p0;
        let (floor, side) = (w.floor / weight, w.side / weight);
        let sweeps = w.sweeps as f64 / w.steps as f64;
        eprintln!(
            "{shape:?} at {degrees}: floor {floor:.5}, walls {side:.5} of the axial weight; \
             dP {:.1e}; {sweeps:.1} sweeps a step; mean speed {:.1e} m/s",
            dp / weight,
            mean_speed(&s)
        );
        // At rest: the floor and the walls carry the axial weight, as in the slice.
        assert!(
            (floor + side - 1.0).abs() < 1e-3,
            "{shape:?}: {floor} + {side}"
        );
        assert!((dp / weight).abs() < 1e-3, "{shape:?}: dP {}", dp / weight);
        // At rest: the mean speed a two-hundredth of the pour's (a rattler may move).
        assert!(mean_speed(&s) < 1e-3, "{shape:?}: {} m/s", mean_speed(&s));
        // How the load splits between floor and walls is left from the settling (static
        // friction is indeterminate; measured: the walls hold -2.4 % in the round pipe,
        // pushing down after the bed's last rebound). The warm start keeps a resting
        // bed well below the sweep bound (50).
        assert!(side.abs() <= 0.5, "{shape:?}: walls {side}");
        assert!(sweeps < 25.0, "{shape:?}: {sweeps} sweeps a step");
        for k in 0..s.len() {
            assert!(
                pipe.holds(0.0015, s.x[k], s.z[k], 1e-12),
                "{shape:?}: {k} left"
            );
            assert!((0.0015 - 1e-12..=pipe.height - 0.0015 + 1e-12).contains(&s.y[k]));
        }
    }
}

#[test]
fn a_stepper_restored_from_its_state_goes_on_bit_for_bit_with_the_contact_solve() {
    // The warm start (the last step's impulses) is part of the state.
    let (pipe, mut s) = bed(Shape::Round);
    let g = [0.0, -9.81, 0.0];
    let mut stepper = Stepper3::new(pipe, rough(0.5), solved());
    run(&mut stepper, &mut s, g, 8_000);
    let mut copy = s.clone();
    let mut restored = Stepper3::new(pipe, rough(0.5), solved());
    restored.restore(stepper.state());
    let w = run(&mut stepper, &mut s, g, 1_000);
    run(&mut restored, &mut copy, g, 1_000);
    assert!(w.sweeps > 1_000, "the solve worked: {} sweeps", w.sweeps);
    assert!(s == copy, "the restored stepper parted");
}

#[test]
fn a_pour_settles_a_random_bed_on_the_floor_the_same_each_time() {
    // 300 spheres placed at random in a closed round pipe 3 cm wide and 0.1 m high,
    // poured with mu = 0.3: they land and rest, nowhere overlapping, as a bed whose
    // solids fraction lies between random loose and random close packing.
    use plugflow::pipe3d::particles::random;
    use plugflow::pipe3d::pour::{mean_speed, pour};
    let pipe = Pipe3 {
        shape: Shape::Round,
        width: 0.03,
        height: 0.1,
        axial: Axial::Closed,
    };
    let p = rough(0.3);
    let (d, r) = (p.diameter, p.radius());
    let poured = || {
        let mut s = random(&pipe, d, 300, &mut Random::new(3)).unwrap();
        let report = pour(&mut s, p, pipe, Settings3::default(), [0.0, -9.81, 0.0], DT);
        (s, report)
    };
    let (s, report) = poured();
    eprintln!("{report:?}");
    assert!(report.rested, "{report:?}");
    assert!(mean_speed(&s) == 0.0, "velocities cleared");
    let mut closest = f64::INFINITY;
    for a in 0..s.len() {
        assert!(pipe.holds(r, s.x[a], s.z[a], 1e-12), "{a} left");
        for b in a + 1..s.len() {
            let (pa, pb) = (s.position(a), s.position(b));
            let k = [pa[0] - pb[0], pa[1] - pb[1], pa[2] - pb[2]];
            closest = closest.min((k[0] * k[0] + k[1] * k[1] + k[2] * k[2]).sqrt());
        }
    }
    assert!(closest > (1.0 - 1e-3) * d, "overlap {}", 1.0 - closest / d);
    // The bed's solids fraction below its 9th-decile height.
    let mut heights: Vec<f64> = s.y.clone();
    heights.sort_by(f64::total_cmp);
    let top = heights[270];
    let area = std::f64::consts::PI * 0.015f64.powi(2);
    let fraction = 270.0 * p.volume() / (area * top);
    eprintln!("solids fraction {fraction:.3} below {top:.4} m");
    assert!((0.5..0.66).contains(&fraction), "{fraction}");
    let (again, _) = poured();
    assert!(s == again, "the same pour twice");
}
