//! Homogeneous cooling of a dilute granular gas: Haff's law (test 4).
//!
//! Haff, J. Fluid Mech. 134 (1983) 401: a homogeneous gas of inelastic spheres cools as
//! `T(t) = T0 / (1 + t/t0)^2`. In 2-D (hard disks, diameter d, number density n, T the
//! variance of one velocity component) the Enskog collision frequency is
//! `omega = 2 n d g2(d) sqrt(pi T)` and each collision loses `(1 - e^2) m_red (g.n)^2 / 2`;
//! averaging over a Maxwellian gives `dT/dt = -(1 - e^2) omega T / 2`, so
//! `t0 = 4 / ((1 - e^2) omega_0)` (Brilliantov & Poeschel, Kinetic Theory of Granular
//! Gases, OUP 2004, ch. 6, with d = 2). Contact value for hard disks (Henderson,
//! Mol. Phys. 30 (1975) 971): `g2 = (1 - 7 phi / 16) / (1 - phi)^2`.

use plugflow::collisions::{CollisionScheme, CollisionSettings, Forcing, ParticleStepper};
use plugflow::particles::{
    granular_temperature, initial_particles, Axial, Container, InitialLayout, ParticleProperties,
    Random,
};

#[test]
fn dilute_gas_cools_by_haffs_law() {
    let e = 0.9;
    let properties = ParticleProperties {
        restitution: e,
        wall_restitution: 1.0, // elastic side walls: only collisions cool the gas
        ..ParticleProperties::paper()
    };
    let container = Container {
        width: 0.06,
        height: 1.5,
        axial: Axial::Periodic,
    };
    let area = container.width * container.height;
    let count = (0.05 * area / properties.disk_area()).round() as usize; // phi = 0.05
    let phi = count as f64 * properties.disk_area() / area;
    let n = count as f64 / area;
    let g2 = (1.0 - 7.0 * phi / 16.0) / (1.0 - phi).powi(2);
    for scheme in [CollisionScheme::Simplified, CollisionScheme::EventDriven] {
        let mut worst = 0.0f64;
        for seed in [1u64, 2] {
            let mut p = initial_particles(
                count,
                &properties,
                &container,
                InitialLayout::Random,
                0.0,
                seed,
            )
            .unwrap();
            // Maxwellian start (Box-Muller), unit variance per component.
            let mut random = Random::new(100 + seed);
            for k in 0..count {
                let (u1, u2) = (1.0 - random.next_f64(), random.next_f64());
                let radius = (-2.0 * u1.ln()).sqrt();
                let angle = std::f64::consts::TAU * u2;
                p.vx[k] = radius * angle.cos();
                p.vy[k] = radius * angle.sin();
            }
            let t_start = granular_temperature(&p);
            let omega =
                2.0 * n * properties.diameter * g2 * (std::f64::consts::PI * t_start).sqrt();
            let t0 = 4.0 / ((1.0 - e * e) * omega);
            let settings = CollisionSettings {
                scheme,
                ..CollisionSettings::default()
            };
            let mut stepper = ParticleStepper::new(properties, container, settings, count);
            let dt = 5e-5;
            let steps = (2.0 * t0 / dt).round() as usize;
            for s in 1..=steps {
                stepper.step(
                    &mut p,
                    Forcing::Uniform { ax: 0.0, ay: 0.0 },
                    dt,
                    (s - 1) as f64 * dt,
                );
                if s % (steps / 8) == 0 {
                    let t = s as f64 * dt;
                    let haff = t_start / (1.0 + t / t0).powi(2);
                    let ratio = granular_temperature(&p) / haff;
                    eprintln!(
                        "{scheme:?} seed {seed}: t/t0 = {:.2}, T/T_Haff = {ratio:.4}",
                        t / t0
                    );
                    worst = worst.max((ratio - 1.0).abs());
                }
            }
        }
        eprintln!("{scheme:?}: N = {count}, phi = {phi:.4}, g2 = {g2:.4}, worst |T/T_Haff - 1| = {worst:.4}");
        assert!(worst < 0.10, "{scheme:?}: {worst}");
    }
}
