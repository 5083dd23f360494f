//! One coupled time step of the 3-D pipe (issue 16): the stages of
//! [`crate::simulation`] on the 3-D grid, in the same order (docs/model.md §5.1, §10).
//!
//! 1. **voidage**: each sphere's volume split exactly over its cells
//!    ([`crate::coupling::voidage3d`]), relative to their open volume, floored at `eps_m`;
//! 2. **weights**: trilinear stencils to the u, w, v faces and the cells;
//! 3. **exchange**: `c_k = V_p beta(eps_k, |u - v_k|) / (1 - eps_k)` at the current slip,
//!    face sums `K_f`, `M_f`;
//! 4. **gas**: one step of [`GasSolver3`] with the implicit drag;
//! 5. **forces**: drag at the new gas velocity with the same weights (so the gas loses
//!    exactly what the spheres gain), `-V_p grad p` (with the mean gradient `-G`) and
//!    gravity, as accelerations;
//! 6. **spheres**: [`Stepper3`] with those accelerations.
//!
//! With `particle_substeps = k > 1`, stages 1-5 run at the first of every `k` steps with
//! the gas step `k dt`, and the spheres take the other steps under the forces of stage
//! 5 held (docs/model.md §5.2); when the collision step puts the storage in a new order,
//! the held forces follow their spheres.

use crate::coupling::drag::{DragLaw, PreparedDrag};
use crate::coupling::exchange3d::{GasFields3, MomentumExchange3};
use crate::coupling::interpolation3d::InterpolationWeights3;
use crate::coupling::voidage3d::Voidage3dCalculator;
use crate::coupling::CouplingError;
use crate::gas::{Drive, GasError, GasProperties, SolverSettings};
use crate::gas3d::{GasSolver3, GasState3, GasStepReport3, ParticleSource3};
use crate::grid3d::Grid3;
use crate::particles::ParticleProperties;
use crate::pipe3d::{Forcing3, Pipe3, Settings3, Spheres, Stats3, Stepper3};

/// What a coupled 3-D simulation is built from.
#[derive(Debug, Clone)]
pub struct Setup3 {
    /// The gas grid; its shape, width and length are the pipe's.
    pub grid: Grid3,
    /// Gas properties (gravity along the axis and across, as the spheres').
    pub gas: GasProperties,
    /// How the periodic gas is driven.
    pub drive: Drive,
    /// Gas solver settings.
    pub solver: SolverSettings,
    /// The spheres' material.
    pub particles: ParticleProperties,
    /// The collision step's settings.
    pub collisions: Settings3,
    /// The drag law.
    pub drag: DragLaw,
    /// Minimum voidage eps_m \[-\].
    pub minimum_voidage: f64,
    /// Superficial gas velocity of the start [m/s].
    pub initial_superficial_velocity: f64,
    /// Particle steps per gas step, k >= 1.
    pub particle_substeps: u32,
}

/// Why a coupled 3-D step could not be made.
#[derive(Debug, thiserror::Error)]
pub enum Simulation3Error {
    /// The coupling refused its inputs.
    #[error(transparent)]
    Coupling(#[from] CouplingError),
    /// The gas solver failed.
    #[error("gas at t = {time} s: {source}")]
    Gas { time: f64, source: GasError },
}

/// The axial forces of a coupled step \[N\]: on the gas and on the spheres.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AxialBudget3 {
    /// Drag the spheres felt (sum of `F_drag,y`).
    pub particle_drag: f64,
    /// `-V_p dp/dy` summed over the spheres (the mean gradient included).
    pub particle_pressure: f64,
    /// The spheres' weight along the axis.
    pub particle_gravity: f64,
    /// The forces on the gas.
    pub gas: crate::gas3d::AxialForces3,
}

/// A coupled 3-D gas-sphere simulation.
pub struct Simulation3 {
    pipe: Pipe3,
    properties: ParticleProperties,
    gravity: [f64; 3],
    /// `-rho_g g_x`: the gas's pressure gradient across where it rests [Pa/m].
    hydrostatic_x: f64,
    solver: GasSolver3,
    state: GasState3,
    source: ParticleSource3,
    voidage: Voidage3dCalculator,
    cell_voidage: Vec<f64>,
    weights: InterpolationWeights3,
    exchange: MomentumExchange3,
    drag: PreparedDrag,
    spheres: Spheres,
    stepper: Stepper3,
    gradient: [Vec<f64>; 3],
    drag_force: Vec<[f64; 3]>,
    acceleration: [Vec<f64>; 3],
    /// Reordering workspace.
    scratch: Vec<f64>,
    time: f64,
    /// Particle steps taken.
    steps: u64,
    particle_substeps: u32,
    /// The last gas step's report and the budget of its forces (held over the k steps).
    last: Option<(GasStepReport3, AxialBudget3)>,
}

impl Simulation3 {
    /// The gas at rest but for its start velocity, the spheres as given.
    pub fn new(setup: &Setup3, spheres: Spheres) -> Result<Simulation3, Simulation3Error> {
        let grid = setup.grid.clone();
        let pipe = Pipe3 {
            shape: grid.shape,
            width: grid.width,
            height: grid.height,
            axial: crate::particles::Axial::Periodic,
        };
        let mut voidage =
            Voidage3dCalculator::new(&grid, setup.particles.diameter, setup.minimum_voidage)?;
        let mut cell_voidage = vec![1.0; grid.cell_count()];
        voidage.update(&grid, &spheres.x, &spheres.y, &spheres.z, &mut cell_voidage);
        let mut solver = GasSolver3::new(grid.clone(), setup.gas, setup.drive, setup.solver);
        let state = solver
            .initial_state(&cell_voidage, setup.initial_superficial_velocity)
            .map_err(|source| Simulation3Error::Gas { time: 0.0, source })?;
        let n = spheres.len();
        let d = setup.particles.diameter;
        Ok(Simulation3 {
            pipe,
            properties: setup.particles,
            gravity: [-setup.gas.cross_gravity, -setup.gas.gravity, 0.0],
            hydrostatic_x: -setup.gas.density * setup.gas.cross_gravity,
            source: ParticleSource3::none(&grid),
            exchange: MomentumExchange3::new(&grid),
            gradient: [
                vec![0.0; grid.x_face_count()],
                vec![0.0; grid.y_face_count()],
                vec![0.0; grid.z_face_count()],
            ],
            drag: PreparedDrag::new(setup.drag, d, setup.gas.density, setup.gas.viscosity),
            stepper: Stepper3::new(pipe, setup.particles, setup.collisions),
            solver,
            state,
            voidage,
            cell_voidage,
            weights: InterpolationWeights3::default(),
            spheres,
            drag_force: vec![[0.0; 3]; n],
            acceleration: [vec![0.0; n], vec![0.0; n], vec![0.0; n]],
            scratch: Vec::new(),
            time: 0.0,
            steps: 0,
            particle_substeps: setup.particle_substeps.max(1),
            last: None,
        })
    }

    /// The spheres.
    pub fn spheres(&self) -> &Spheres {
        &self.spheres
    }

    /// The gas.
    pub fn gas(&self) -> &GasState3 {
        &self.state
    }

    /// The gas solver (its averages and forces).
    pub fn gas_solver(&self) -> &GasSolver3 {
        &self.solver
    }

    /// Cell voidage of the last step.
    pub fn cell_voidage(&self) -> &[f64] {
        &self.cell_voidage
    }

    /// Simulated time \[s\].
    pub fn time(&self) -> f64 {
        self.time
    }

    /// The accelerations the spheres take from the last gas step (held over the `k`
    /// particle steps), per slot [m/s^2].
    pub fn held_accelerations(&self) -> [&[f64]; 3] {
        let [x, y, z] = &self.acceleration;
        [x, y, z]
    }

    /// Sphere diameter d_p \[m\].
    pub fn diameter(&self) -> f64 {
        self.properties.diameter
    }

    /// The pipe the spheres move in.
    pub fn pipe(&self) -> &Pipe3 {
        &self.pipe
    }

    /// One coupled step of `dt` \[s\]; returns the gas report, the collision statistics
    /// and the axial budget.
    pub fn step(
        &mut self,
        dt: f64,
    ) -> Result<(GasStepReport3, Stats3, AxialBudget3), Simulation3Error> {
        let k = self.particle_substeps;
        let coupled = match self.last {
            Some(last) if !self.steps.is_multiple_of(k as u64) => last,
            _ => self.couple(dt * k as f64)?,
        };
        self.last = Some(coupled);
        let forcing = Forcing3::PerParticle {
            ax: &self.acceleration[0],
            ay: &self.acceleration[1],
            az: &self.acceleration[2],
        };
        let stats = self.stepper.step(&mut self.spheres, forcing, dt, self.time);
        if stats.reordered && k > 1 {
            // The held forces follow their spheres into the new slots.
            let order = self.stepper.permutation();
            for a in &mut self.acceleration {
                self.scratch.clear();
                self.scratch.extend(order.iter().map(|&m| a[m as usize]));
                std::mem::swap(a, &mut self.scratch);
            }
        }
        self.time += dt;
        self.steps += 1;
        Ok((coupled.0, stats, coupled.1))
    }

    /// Stages 1-5 over the gas step `dt` \[s\]: voidage, weights, exchange, gas, the
    /// spheres' accelerations; the gas report and the budget.
    fn couple(&mut self, dt: f64) -> Result<(GasStepReport3, AxialBudget3), Simulation3Error> {
        // The grid is the solver's; borrowed field by field (no copy in the time loop).
        let grid = self.solver.grid();
        let s = &self.spheres;
        self.voidage
            .update(grid, &s.x, &s.y, &s.z, &mut self.cell_voidage);
        self.weights.update(grid, &s.x, &s.y, &s.z);
        let volume = self.properties.volume();
        let law = self.drag;
        let fields = GasFields3 {
            u: &self.state.u,
            w: &self.state.w,
            v: &self.state.v,
            voidage: &self.cell_voidage,
        };
        let velocity = (&s.vx[..], &s.vy[..], &s.vz[..]);
        self.exchange
            .accumulate_at_slip(&self.weights, fields, velocity, |eps, slip| {
                volume * law.beta_over_solids(eps, slip)
            });
        self.fill_source();
        let report = self
            .solver
            .step(&mut self.state, &self.cell_voidage, &self.source, dt)
            .map_err(|source| Simulation3Error::Gas {
                time: self.time,
                source,
            })?;
        let budget = self.particle_forces();
        let gas = self.solver.axial_forces(&self.state, &self.source);
        Ok((report, AxialBudget3 { gas, ..budget }))
    }

    fn fill_source(&mut self) {
        let open = self.solver.grid().total_open_volume();
        let e = &self.exchange;
        let src = &mut self.source;
        src.x_face_coefficient
            .copy_from_slice(&e.x_faces.coefficient);
        src.x_face_momentum.copy_from_slice(&e.x_faces.momentum);
        src.z_face_coefficient
            .copy_from_slice(&e.z_faces.coefficient);
        src.z_face_momentum.copy_from_slice(&e.z_faces.momentum);
        src.y_face_coefficient
            .copy_from_slice(&e.y_faces.coefficient);
        src.y_face_momentum.copy_from_slice(&e.y_faces.momentum);
        src.solids_superficial_velocity =
            self.spheres.vy.iter().sum::<f64>() * self.properties.volume() / open;
    }

    /// Stage 5: each sphere's acceleration from drag, pressure gradient and gravity;
    /// their axial sums.
    fn particle_forces(&mut self) -> AxialBudget3 {
        let grid = self.solver.grid();
        pressure_gradients(grid, &self.state, self.hydrostatic_x, &mut self.gradient);
        let s = &self.spheres;
        let fields = GasFields3 {
            u: &self.state.u,
            w: &self.state.w,
            v: &self.state.v,
            voidage: &self.cell_voidage,
        };
        self.drag_force.resize(s.len(), [0.0; 3]);
        let velocity = (&s.vx[..], &s.vy[..], &s.vz[..]);
        self.exchange
            .drag(&self.weights, fields, velocity, &mut self.drag_force);
        let (volume, mass) = (self.properties.volume(), self.properties.mass());
        let mut budget = AxialBudget3::default();
        let [gx, gy, gz] = &self.gradient;
        for (k, stencils) in self.weights.all().iter().enumerate() {
            let pressure = [
                -volume * stencils.x_face.apply(gx),
                -volume * stencils.y_face.apply(gy),
                -volume * stencils.z_face.apply(gz),
            ];
            let f = self.drag_force[k];
            for axis in 0..3 {
                self.acceleration[axis][k] = (f[axis] + pressure[axis]) / mass + self.gravity[axis];
            }
            budget.particle_drag += f[1];
            budget.particle_pressure += pressure[1];
        }
        budget.particle_gravity = s.len() as f64 * mass * self.gravity[1];
        budget
    }
}

/// Pressure gradients at the faces [Pa/m]: `dp/dx` on the x-faces, `dp/dy - G` on the
/// y-faces, `dp/dz` on the z-faces. On a wall face, or a face next to a blocked cell,
/// the gas is at rest: the hydrostatic gradient across (`-rho_g g_x` on x-faces, 0 on
/// z-faces).
fn pressure_gradients(
    grid: &Grid3,
    state: &GasState3,
    hydrostatic_x: f64,
    out: &mut [Vec<f64>; 3],
) {
    let p = &state.pressure;
    let (nx, nz, ny) = (grid.nx, grid.nz, grid.ny);
    let blocked = |i: usize, k: usize| grid.is_blocked(grid.cell(i, k, 0));
    let [gx, gy, gz] = out;
    for j in 0..ny {
        for k in 0..nz {
            for i in 0..=nx {
                let face = grid.x_face(i, k, j);
                gx[face] = if i == 0 || i == nx || blocked(i - 1, k) || blocked(i, k) {
                    hydrostatic_x
                } else {
                    (p[grid.cell(i, k, j)] - p[grid.cell(i - 1, k, j)]) / grid.dx
                };
            }
        }
        for k in 0..=nz {
            for i in 0..nx {
                let face = grid.z_face(i, k, j);
                gz[face] = if k == 0 || k == nz || blocked(i, k - 1) || blocked(i, k) {
                    0.0
                } else {
                    (p[grid.cell(i, k, j)] - p[grid.cell(i, k - 1, j)]) / grid.dz
                };
            }
        }
        let js = grid.south(j);
        for k in 0..nz {
            for i in 0..nx {
                let (n, s) = (grid.cell(i, k, j), grid.cell(i, k, js));
                gy[grid.y_face(i, k, j)] = if blocked(i, k) {
                    -state.driving_gradient
                } else {
                    (p[n] - p[s]) / grid.dy - state.driving_gradient
                };
            }
        }
    }
}
