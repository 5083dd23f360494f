//! Voidage in 3-D (docs/model.md §10.2): the exact volume of a sphere in a box, its
//! split over the cells of a square duct or a round pipe, and the cell voidage.

use std::f64::consts::{FRAC_PI_2, PI};

use plugflow::coupling::voidage::disk_area_quadrant;
use plugflow::coupling::voidage3d::{
    sphere_box_volume, sphere_octant_volume, split_sphere_volume, SphereShares, Voidage3dCalculator,
};
use plugflow::coupling::CouplingError;
use plugflow::grid3d::{Grid3, Shape};
use proptest::prelude::*;

const D: f64 = 0.003;
const R: f64 = 0.5 * D;
const INF: f64 = f64::INFINITY;

fn sphere_volume(r: f64) -> f64 {
    4.0 / 3.0 * PI * r * r * r
}

/// The paper's pipe in 3-D: W = 6 cm, H = 0.9 m, 6 x 6 x 45 cells of 1 x 1 x 2 cm.
fn paper_grid(shape: Shape) -> Grid3 {
    Grid3::new(6, 6, 45, 0.06, 0.9, shape).unwrap()
}

/// Small deterministic generator (splitmix64) for the quadrature's random boxes.
struct SplitMix(u64);
impl SplitMix {
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn between(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }
}

/// `int_a^b f` by tanh-sinh quadrature (step `h`, `|t| <= 4`): exponentially
/// convergent for integrands analytic inside `(a, b)`, algebraic endpoint
/// singularities included.
fn tanh_sinh(f: impl Fn(f64) -> f64, a: f64, b: f64, h: f64) -> f64 {
    let (mid, half) = (0.5 * (a + b), 0.5 * (b - a));
    let n = (4.0 / h) as i32;
    let mut sum = 0.0;
    for m in -n..=n {
        let t = m as f64 * h;
        let u = FRAC_PI_2 * t.sinh();
        let weight = FRAC_PI_2 * t.cosh() / (u.cosh() * u.cosh());
        sum += weight * f(mid + half * u.tanh());
    }
    sum * h * half
}

/// Area of the disk of radius `rho` centred at the origin in `[x0, x1] x [y0, y1]`, by
/// inclusion-exclusion of the 2-D closed form (`disk_area_quadrant`).
fn disk_rectangle_area(rho: f64, [x0, x1, y0, y1]: [f64; 4]) -> f64 {
    let q = |a, b| disk_area_quadrant(rho, a, b);
    q(x1, y1) - q(x0, y1) - q(x1, y0) + q(x0, y0)
}

/// Sphere volume in a box by integrating the exact disk-rectangle area over z, an
/// independent check of the 3-D closed form: `V = int A(sqrt(r^2 - z^2)) dz`, split
/// where the disk starts to cross a side or a corner of the rectangle (there the
/// area has a `(z - z*)^(3/2)` kink), each piece by tanh-sinh.
fn quadrature_box_volume(c: [f64; 3], r: f64, lo: [f64; 3], hi: [f64; 3], h: f64) -> f64 {
    let rect = [lo[0] - c[0], hi[0] - c[0], lo[1] - c[1], hi[1] - c[1]];
    let (z0, z1) = ((lo[2] - c[2]).max(-r), (hi[2] - c[2]).min(r));
    if z1 <= z0 {
        return 0.0;
    }
    let mut cuts = vec![z0, z1];
    let mut add = |d2: f64| {
        if d2 < r * r {
            let z = (r * r - d2).sqrt();
            cuts.extend([z, -z]);
        }
    };
    for &d in &rect {
        add(d * d);
    }
    for &dx in &rect[..2] {
        for &dy in &rect[2..] {
            add(dx * dx + dy * dy);
        }
    }
    cuts.retain(|&z| (z0..=z1).contains(&z));
    cuts.sort_by(f64::total_cmp);
    let area = |z: f64| disk_rectangle_area(((r - z) * (r + z)).max(0.0).sqrt(), rect);
    cuts.windows(2)
        .filter(|w| w[1] > w[0])
        .map(|w| tanh_sinh(area, w[0], w[1], h))
        .sum()
}

#[test]
fn sphere_inside_a_box_holds_its_whole_volume() {
    let v = sphere_volume(0.7);
    let c = [0.1, -0.2, 0.3];
    let inside = sphere_box_volume(c, 0.7, [-0.6, -0.9, -0.4], [0.8, 0.5, 1.0]);
    assert!((inside - v).abs() <= 2e-16 * v);
    assert_eq!(sphere_box_volume(c, 0.7, [0.8, -INF, -INF], [INF; 3]), 0.0);
    // An empty box holds nothing.
    assert_eq!(sphere_box_volume(c, 0.7, [0.0; 3], [0.0, 1.0, 1.0]), 0.0);
}

#[test]
fn half_space_cuts_give_the_spherical_cap() {
    // A plane at height h above the sphere's lowest point leaves a cap of
    // pi h^2 (3 r - h) / 3 below it, on every axis and from either side.
    let r = 1.3;
    let c = [0.4, -0.1, 2.0];
    for step in 0..=26 {
        let h = step as f64 * 0.1;
        let cap = PI * h * h * (3.0 * r - h) / 3.0;
        for axis in 0..3 {
            let (mut lo, mut hi) = ([-INF; 3], [INF; 3]);
            hi[axis] = c[axis] - r + h;
            let below = sphere_box_volume(c, r, lo, hi);
            hi[axis] = INF;
            lo[axis] = c[axis] + r - h;
            let above = sphere_box_volume(c, r, lo, hi);
            let tol = 1e-15 * sphere_volume(r);
            assert!((below - cap).abs() <= tol, "h = {h}: {below} against {cap}");
            assert!((above - cap).abs() <= tol, "h = {h}: {above} against {cap}");
        }
    }
}

#[test]
fn sphere_on_a_corner_an_edge_or_a_face_holds_an_eighth_a_quarter_or_a_half() {
    let r = 0.25;
    let v = sphere_volume(r);
    let c = [1.0, 2.0, 3.0];
    let around = |lo: [f64; 3], hi: [f64; 3]| sphere_box_volume(c, r, lo, hi);
    let tol = 4e-16 * v;
    // The box's corner, an edge and a face at the centre, from each side.
    assert!((around([1.0, 2.0, 3.0], [2.0, 3.0, 4.0]) - v / 8.0).abs() <= tol);
    assert!((around([0.0, 1.0, 2.0], [1.0, 2.0, 3.0]) - v / 8.0).abs() <= tol);
    assert!((around([0.0, 2.0, 0.0], [1.0, 3.0, 9.0]) - v / 4.0).abs() <= tol);
    assert!((around([1.0, 0.0, 3.0], [9.0, 9.0, 9.0]) - v / 4.0).abs() <= tol);
    assert!((around([-9.0, -9.0, 3.0], [9.0, 9.0, 9.0]) - v / 2.0).abs() <= tol);
    // The octant primitive: the eight octants of the centre add up to the sphere.
    let mut sum = 0.0;
    for s in 0..8 {
        let sign = |bit: usize| if s & bit == 0 { 1.0 } else { -1.0 };
        let part = sphere_box_volume(
            [0.0; 3],
            r,
            [
                0.0f64.min(sign(1) * INF),
                0.0f64.min(sign(2) * INF),
                0.0f64.min(sign(4) * INF),
            ],
            [
                0.0f64.max(sign(1) * INF),
                0.0f64.max(sign(2) * INF),
                0.0f64.max(sign(4) * INF),
            ],
        );
        assert!((part - v / 8.0).abs() <= tol);
        sum += part;
    }
    assert!((sum - v).abs() <= tol);
    assert!((sphere_octant_volume(r, 0.0, 0.0, 0.0) - v / 8.0).abs() <= tol);
}

#[test]
fn octant_volume_has_the_spheres_symmetries() {
    // Permuting the three bounds, or reflecting one (x < a against x > -a), leaves
    // the volume as the geometry says.
    let r = 1.0;
    let v = sphere_volume(r);
    let mut rng = SplitMix(7);
    for _ in 0..2000 {
        let (a, b, c) = (
            rng.between(-1.1, 1.1),
            rng.between(-1.1, 1.1),
            rng.between(-1.1, 1.1),
        );
        let o = sphere_octant_volume(r, a, b, c);
        for (p, q, s) in [(b, a, c), (c, b, a), (a, c, b), (b, c, a), (c, a, b)] {
            assert!((sphere_octant_volume(r, p, q, s) - o).abs() <= 1e-15 * v);
        }
        // {x < a, y < b, z < c} + {x > a, y < b, z < c} = {y < b, z < c}.
        let rest = sphere_box_volume([0.0; 3], r, [a, -INF, -INF], [INF, b, c]);
        let both = sphere_octant_volume(r, INF, b, c);
        assert!((o + rest - both).abs() <= 1e-15 * v);
        // Reflection: {x > a} is {x < -a} mirrored.
        assert!((rest - sphere_octant_volume(r, -a, b, c)).abs() <= 1e-15 * v);
    }
}

#[test]
fn box_volume_matches_quadrature_of_the_exact_disk_area() {
    // 2000 random boxes around or across a unit sphere, and boxes with a corner
    // near the surface (where the closed form is a small difference of large terms).
    let r = 1.0;
    let v = sphere_volume(r);
    let mut rng = SplitMix(2024);
    let mut worst = 0.0f64;
    for n in 0..2000 {
        let mut lo = [0.0; 3];
        let mut hi = [0.0; 3];
        for axis in 0..3 {
            lo[axis] = rng.between(-1.3, 0.9);
            hi[axis] = lo[axis] + rng.between(0.02, 2.2);
        }
        if n % 4 == 0 {
            // A corner just inside the surface: lo on a ray, at 0.97 to 0.9999 r.
            let dir = [
                rng.between(0.1, 1.0),
                rng.between(0.1, 1.0),
                rng.between(0.1, 1.0),
            ];
            let len = (dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]).sqrt();
            let at = rng.between(0.97, 0.9999) / len;
            lo = dir.map(|d| d * at);
            hi = [2.0; 3];
        }
        let exact = sphere_box_volume([0.0; 3], r, lo, hi);
        let numeric = quadrature_box_volume([0.0; 3], r, lo, hi, 1.0 / 64.0);
        worst = worst.max((exact - numeric).abs() / v);
    }
    // The quadrature itself: halving the step changes nothing at this level.
    let (lo, hi) = ([-0.3, 0.2, -0.9], [0.6, 1.5, 0.1]);
    let coarse = quadrature_box_volume([0.0; 3], r, lo, hi, 1.0 / 32.0);
    let fine = quadrature_box_volume([0.0; 3], r, lo, hi, 1.0 / 64.0);
    assert!((coarse - fine).abs() < 1e-14 * v);
    println!("sphere-box volume against quadrature: worst {worst:.2e} of the sphere");
    assert!(worst < 1e-10, "worst relative error {worst:e}");
}

/// Checks one sphere's shares: they add up to its volume, each equals the exact
/// volume of the sphere in its cell's box (the periodic image nearest the centre),
/// and none exceeds the cell's open volume. Returns the relative error of the sum.
fn check_shares(grid: &Grid3, centre: [f64; 3], r: f64) -> f64 {
    let shares: SphereShares = split_sphere_volume(grid, centre, r);
    let v = sphere_volume(r);
    let sum: f64 = shares.volumes.iter().sum();
    let mut seen = Vec::new();
    for (&cell, &volume) in shares.cells.iter().zip(&shares.volumes) {
        assert!(cell < grid.cell_count());
        assert!(volume >= -1e-15 * v, "negative share {volume:e}");
        assert!(volume <= grid.open_volume(cell) * (1.0 + 1e-12) + 1e-15 * v);
        if volume != 0.0 {
            assert!(!seen.contains(&cell), "cell {cell} given twice");
            seen.push(cell);
        }
    }
    let y = grid.wrap_y(centre[1]);
    for &cell in &seen {
        let section = grid.section_of(cell);
        let (i, k, j) = (
            section % grid.nx,
            section / grid.nx,
            cell / grid.section_cell_count(),
        );
        let mut y0 = j as f64 * grid.dy;
        if y0 - y > 0.5 * grid.height {
            y0 -= grid.height;
        } else if y - y0 > 0.5 * grid.height {
            y0 += grid.height;
        }
        let lo = [i as f64 * grid.dx, y0, k as f64 * grid.dz];
        let hi = [lo[0] + grid.dx, y0 + grid.dy, lo[2] + grid.dz];
        let exact = sphere_box_volume([centre[0], y, centre[2]], r, lo, hi);
        let given: f64 = (0..8)
            .filter(|&s| shares.cells[s] == cell)
            .map(|s| shares.volumes[s])
            .sum();
        assert!(
            (given - exact).abs() <= 1e-13 * v,
            "cell {cell}: {given} against {exact}"
        );
    }
    (sum - v).abs() / v
}

#[test]
fn sphere_inside_one_cell_gives_it_exactly_its_volume() {
    for shape in [Shape::Square, Shape::Round] {
        let grid = paper_grid(shape);
        let shares = split_sphere_volume(&grid, [0.025, 0.43, 0.035], R);
        assert_eq!(shares.cells[0], grid.cell(2, 3, 21));
        assert_eq!(shares.volumes[0], sphere_volume(R));
        assert!(shares.volumes[1..].iter().all(|&v| v == 0.0));
    }
}

#[test]
fn sphere_across_the_periodic_seam_gives_volume_to_the_top_and_bottom_rows() {
    let grid = paper_grid(Shape::Square);
    let v = sphere_volume(R);
    for y in [0.0, 0.2 * R, 0.9 - 0.5 * R, -0.3 * R, 0.9 + 0.1 * R] {
        let centre = [0.025, y, 0.035];
        let error = check_shares(&grid, centre, R);
        assert!(error < 1e-12);
        let shares = split_sphere_volume(&grid, centre, R);
        let row = |j: usize| -> f64 {
            (0..8)
                .filter(|&s| shares.cells[s] / grid.section_cell_count() == j)
                .map(|s| shares.volumes[s])
                .sum()
        };
        // The part below y = 0 = H is a cap of the wrapped offset.
        let t = grid.wrap_y(y);
        let h = if t < 0.5 * grid.height {
            R - t
        } else {
            R - (grid.height - t)
        };
        let cap = PI * h * h * (3.0 * R - h) / 3.0;
        let (top, bottom) = (row(44), row(0));
        let small = if t < 0.5 * grid.height { top } else { bottom };
        assert!(
            (small - cap).abs() < 1e-15 * v,
            "y = {y}: {small} against {cap}"
        );
        assert!((top + bottom - v).abs() < 1e-15 * v);
    }
}

#[test]
fn spheres_at_the_duct_walls_edges_and_corners() {
    let grid = paper_grid(Shape::Square);
    let w = grid.width;
    let mut worst = 0.0f64;
    // Touching one wall, two walls (an edge of the duct), at a cell corner by a wall,
    // and pushed through a wall by round-off (moved back onto it).
    for centre in [
        [R, 0.31, 0.035],
        [w - R, 0.31, 0.01],
        [R, 0.02, w - R],
        [0.01 + 0.3 * R, 0.04, R],
    ] {
        worst = worst.max(check_shares(&grid, centre, R));
    }
    let clamped = split_sphere_volume(&grid, [-1e-12, 0.5, 0.02], R);
    let onto = split_sphere_volume(&grid, [R, 0.5, 0.02], R);
    assert_eq!(clamped, onto);
    let clamped = split_sphere_volume(&grid, [w + 1e-9, 0.5, w + 1e-9], R);
    let onto = split_sphere_volume(&grid, [w - R, 0.5, w - R], R);
    assert_eq!(clamped, onto);
    assert!(worst < 1e-12, "{worst:e}");
}

#[test]
fn spheres_touching_the_round_wall_stay_in_the_open_part_of_the_cut_cells() {
    // Centres on the cylinder of radius W/2 - r at 3600 angles; on the paper's grid
    // and on a fine one (cells one diameter wide). Every share lies in the pipe, so
    // it is at most its cell's open volume (checked in `check_shares`).
    let mut worst = 0.0f64;
    for grid in [
        paper_grid(Shape::Round),
        Grid3::new(20, 20, 300, 0.06, 0.9, Shape::Round).unwrap(),
    ] {
        let half = 0.5 * grid.width;
        for n in 0..3600 {
            let angle = n as f64 * PI / 1800.0;
            let rho = half - R;
            let centre = [
                half + rho * angle.cos(),
                0.1 + 1e-4 * n as f64,
                half + rho * angle.sin(),
            ];
            worst = worst.max(check_shares(&grid, centre, R));
        }
        // Pushed outside by round-off: moved back onto the cylinder.
        let outside = split_sphere_volume(&grid, [half + half - R + 1e-10, 0.3, half], R);
        let onto = split_sphere_volume(&grid, [half + half - R, 0.3, half], R);
        for s in 0..8 {
            assert_eq!(outside.cells[s], onto.cells[s]);
            assert!((outside.volumes[s] - onto.volumes[s]).abs() < 1e-15 * sphere_volume(R));
        }
    }
    println!("round wall: worst sum error {worst:.2e}");
    assert!(worst < 1e-12, "{worst:e}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]
    /// Volume conservation anywhere: centres uniform in the pipe, or snapped onto a
    /// face plane, an edge or a corner of the cells, or onto the seam (sub-radius
    /// offsets); each share equal to the sphere's volume in its cell's box.
    #[test]
    fn split_sums_to_the_sphere_volume_anywhere(
        u in 0.0f64..1.0, v in 0.0f64..1.0, s in 0.0f64..1.0, snap in 0u8..16, round in any::<bool>(),
        fine in any::<bool>(),
    ) {
        let shape = if round { Shape::Round } else { Shape::Square };
        let grid = if fine {
            Grid3::new(20, 20, 300, 0.06, 0.9, shape).unwrap()
        } else {
            paper_grid(shape)
        };
        let snap_to = |p: f64, d: f64, bit: u8, offset: f64| {
            if snap & bit != 0 { (p / d).round() * d + (offset - 0.5) * R } else { p }
        };
        let inside = |p: f64| p.clamp(R, grid.width - R);
        let mut x = inside(snap_to(R + u * (grid.width - 2.0 * R), grid.dx, 1, v));
        let mut z = inside(snap_to(R + v * (grid.width - 2.0 * R), grid.dz, 2, s));
        let mut y = snap_to(s * grid.height, grid.dy, 4, u);
        if snap & 8 != 0 {
            // Onto the seam y = 0 = H, from either side.
            y = (u - 0.5) * R;
        }
        if round {
            // Into the pipe: the disk of radius W/2 - r.
            let half = 0.5 * grid.width;
            let (a, b) = (x - half, z - half);
            let limit = half - R;
            let rho = (a * a + b * b).sqrt();
            if rho > limit {
                x = half + a * limit / rho;
                z = half + b * limit / rho;
            }
        }
        let error = check_shares(&grid, [x, y, z], R);
        prop_assert!(error < 1e-12, "relative error {:e}", error);
    }
}

#[test]
fn simple_cubic_lattice_gives_a_uniform_voidage_in_the_duct() {
    // Spheres of diameter d = 2 mm on a simple cubic lattice of spacing s = 2.5 mm
    // (4 x 4 x 8 per 1 x 1 x 2 cm cell), shifted by an arbitrary offset: every cell
    // holds the same solid volume, eps = 1 - (pi / 6) (d / s)^3.
    let grid = paper_grid(Shape::Square);
    let spacing = 0.0025;
    let d = 0.002;
    let offset = [0.0011, 0.00037, 0.0013];
    let (mut x, mut y, mut z) = (Vec::new(), Vec::new(), Vec::new());
    for a in 0..24 {
        for b in 0..360 {
            for c in 0..24 {
                x.push(offset[0] + a as f64 * spacing);
                y.push(offset[1] + b as f64 * spacing);
                z.push(offset[2] + c as f64 * spacing);
            }
        }
    }
    let mut calculator = Voidage3dCalculator::new(&grid, d, 0.0).unwrap();
    let mut eps = vec![0.0; grid.cell_count()];
    calculator.update(&grid, &x, &y, &z, &mut eps);
    let expected = 1.0 - PI / 6.0 * (d / spacing).powi(3);
    let worst = eps.iter().map(|e| (e - expected).abs()).fold(0.0, f64::max);
    println!("lattice in the duct: eps {expected:.6}, worst cell {worst:.2e}");
    assert!(worst < 1e-12, "{worst:e}");
}

#[test]
fn lattice_in_the_round_pipe_gives_its_mean_solids_fraction_over_the_open_volume() {
    // A simple cubic lattice (spacing 2.5 mm) of every sphere that fits in the pipe
    // (centre within W/2 - r of the axis): the solid volume given to the cells is the
    // spheres' volume, and its open-volume average is N V_p / V_open.
    for grid in [
        paper_grid(Shape::Round),
        Grid3::new(20, 20, 300, 0.06, 0.9, Shape::Round).unwrap(),
    ] {
        let spacing = 0.0025;
        let d = 0.002;
        let half = 0.5 * grid.width;
        let (mut x, mut y, mut z) = (Vec::new(), Vec::new(), Vec::new());
        for a in 0..24 {
            for c in 0..24 {
                let (xa, zc) = (0.0009 + a as f64 * spacing, 0.0013 + c as f64 * spacing);
                if (xa - half).hypot(zc - half) > half - 0.5 * d {
                    continue;
                }
                for b in 0..360 {
                    x.push(xa);
                    y.push(0.0004 + b as f64 * spacing);
                    z.push(zc);
                }
            }
        }
        let mut calculator = Voidage3dCalculator::new(&grid, d, 0.0).unwrap();
        let mut eps = vec![0.0; grid.cell_count()];
        calculator.update(&grid, &x, &y, &z, &mut eps);
        let solids = x.len() as f64 * sphere_volume(0.5 * d);
        let given: f64 = calculator.solid_volume().iter().sum();
        assert!((given - solids).abs() < 1e-12 * solids);
        // Open-volume average of 1 - eps over the open cells (none blocked here holds
        // solid: checked), against N V_p / V_open.
        let mut average = 0.0;
        for (cell, &e) in eps.iter().enumerate() {
            if grid.is_blocked(cell) {
                assert_eq!(e, 1.0);
                assert!(calculator.solid_volume()[cell] <= 1e-6 * grid.cell_volume());
            } else {
                average += (1.0 - e) * grid.open_volume(cell);
            }
        }
        let lost: f64 = (0..grid.cell_count())
            .filter(|&c| grid.is_blocked(c))
            .map(|c| calculator.solid_volume()[c])
            .sum();
        let fraction = average / grid.total_open_volume();
        let expected = (solids - lost) / grid.total_open_volume();
        let error = (fraction - expected).abs() / expected;
        println!(
            "lattice in the round pipe ({} x {}): N = {}, solids fraction {fraction:.6}, \
             error {error:.1e}, lost to blocked cells {:.1e} of the solids",
            grid.nx,
            grid.nz,
            x.len(),
            (lost / solids).abs()
        );
        assert!(error < 1e-12, "{error:e}");
    }
}

#[test]
fn blocked_cells_have_voidage_one_and_dense_cells_are_floored() {
    // Round pipe, 20 x 20 (cells of one diameter): the corner cells lie outside the
    // circle (blocked). One sphere at a cell's centre gives it 1 - pi/6; two
    // (overlapping, as round-off might crowd them) would give 1 - pi/3, floored at
    // eps_m = 0.4.
    let grid = Grid3::new(20, 20, 300, 0.06, 0.9, Shape::Round).unwrap();
    let mut calculator = Voidage3dCalculator::new(&grid, D, 0.4).unwrap();
    let x = vec![0.0315, 0.0315, 0.0285];
    let y = vec![0.0045, 0.0045, 0.0105];
    let z = vec![0.0315, 0.0315, 0.0285];
    let mut eps = vec![0.0; grid.cell_count()];
    calculator.update(&grid, &x, &y, &z, &mut eps);
    assert!(grid.is_blocked(grid.cell(0, 0, 7)));
    assert_eq!(eps[grid.cell(0, 0, 7)], 1.0);
    assert_eq!(eps[grid.cell(10, 10, 1)], 0.4);
    assert!((eps[grid.cell(9, 9, 3)] - (1.0 - PI / 6.0)).abs() < 1e-12);
    assert_eq!(eps[grid.cell(10, 10, 100)], 1.0);
}

#[test]
fn spheres_larger_than_a_cell_are_refused() {
    let grid = paper_grid(Shape::Round);
    assert!(matches!(
        Voidage3dCalculator::new(&grid, 0.011, 0.4),
        Err(CouplingError::SphereLargerThanCell { .. })
    ));
    assert!(matches!(
        Voidage3dCalculator::new(&grid, 0.003, 1.0),
        Err(CouplingError::OutOfRange { .. })
    ));
    assert!(Voidage3dCalculator::new(&grid, 0.01, 0.4).is_ok());
}
