//! Penalty contact of tongue nodes with rigid obstacles.
//!
//! Each obstacle's signed distance is sampled once on a regular grid around
//! it ([`DistanceGrid`]); a step then costs one trilinear lookup per node and
//! obstacle, the same on the CPU and the GPU. A node at signed distance
//! d < 0 (and d > -thickness) feels the force k_c (-d) n, n the grid's
//! normalised distance gradient, with a per-node stiffness
//! k_c = factor * m_a / dt^2 (see [`contact_stiffness`]): a fixed fraction
//! of the node's own explicit stability limit 4 m / dt^2, so contact never
//! sets the time step and penetrations recover within a few steps.
//!
//! # Coulomb friction
//!
//! Each obstacle has a friction coefficient mu_f ([`DistanceGrid::friction_coefficient`],
//! set for all obstacles by [`ContactParams::friction_coefficient`],
//! per obstacle by `model::Model::set_obstacle_friction`; default 0,
//! frictionless). The law is the regularised (penalty) Coulomb law with a
//! stick/slip return map, the standard one of explicit codes. A node in
//! contact with an obstacle carries a stick anchor a (a displacement, m),
//! set to its displacement u when contact begins and forgotten when it ends.
//! With n = grad d / |grad d| the unit normal, f_n = k_c (-d) >= 0 the
//! normal force and k_t the tangential stiffness:
//!
//! ```text
//! s       = (I - n n) (u - a)              tangential slip since sticking
//! f_trial = -k_t s
//! stick:  |f_trial| <= mu_f f_n  ->  f_t = f_trial                (a unchanged)
//! slip:   |f_trial| >  mu_f f_n  ->  f_t = -mu_f f_n s / |s|,
//!                                    a  <- u - (mu_f f_n / k_t) s / |s|
//! ```
//!
//! so |f_t| <= mu_f f_n always, a sticking node creeps at most
//! mu_f f_n / k_t (the regularisation), and a sliding one is opposed by
//! mu_f f_n along its slip. The tangential stiffness is the normal one,
//! k_t = k_c = factor * m / dt^2: it acts in the tangent plane, orthogonal
//! to the normal spring, so the node's largest contact eigenvalue stays
//! factor * m / dt^2, the same fraction of the explicit limit 4 m / dt^2 as
//! frictionless contact (the time step is unchanged). The anchors are a
//! flat array of one [f64; 3] per node and obstacle (NaN: not in contact),
//! written only by the node's own update in the node pass (no atomics). With
//! mu_f = 0 nothing is computed and the frictionless result is unchanged to
//! the bit.
//!
//! The WGSL twin is `shaders/terms/contact.wgsl`.

use crate::geometry::RigidPose;
use crate::mesh::obstacle::{cross, dot, sub};
use crate::mesh::{MeshError, Obstacle};
use crate::params::Range;

crate::params::parameters! {
    /// Contact settings (scenario section `[contact]`).
    pub struct ContactParams {
        /// Whether the obstacles are in contact at all.
        enabled: bool = true, unit "", range Range::FINITE,
            source "on: the chapter's model has contact";
        /// k_c = stiffness_factor * m / dt^2, dimensionless.
        stiffness_factor: f64 = 0.2, unit "-", range Range::open_closed(0.0, 1.0),
            source "glossa's choice: a fifth of a node's explicit limit 4 m / dt^2 (contact never sets the step)";
        /// Spacing of the distance grids, m (trilinear interpolation is
        /// exact for flat walls; the error on a wall of curvature radius R
        /// is about h^2 / (8 R), 0.05 mm for R = 1 cm).
        grid_spacing_m: f64 = 2e-3, unit "m", range Range::open(1e-5, 0.05),
            source "glossa's choice: 0.05 mm of error on a 1 cm radius";
        /// Coulomb friction coefficient mu_f of every obstacle (per
        /// obstacle: `model::Model::set_obstacle_friction`). The
        /// law: this module's doc.
        friction_coefficient: f64 = 0.0, unit "-", range Range::closed(0.0, 10.0),
            source "0: frictionless, as the chapter", short "friction";
    }
}

/// The most points a distance grid may hold (512 MB of f64; the default
/// tongue's largest obstacle at the default 2 mm spacing has 1.6 x 10^5).
/// Below 2^32, so that a point's index fits the grids' u32 arithmetic.
pub const MAX_GRID_POINTS: usize = 64_000_000;

/// A signed-distance field sampled on a regular grid.
///
/// Its geometry (origin, spacing, points, distances) is fixed when it is
/// built and read through methods, so that the mask of free points
/// derived from it ([`DistanceGrid::sample_near`]) always matches it.
#[derive(Clone, Debug)]
pub struct DistanceGrid {
    pub name: String,
    /// Position of grid point (0, 0, 0), m.
    origin_m: [f64; 3],
    /// Grid spacing, m.
    spacing_m: f64,
    /// Points per axis.
    dims: [u32; 3],
    /// Signed distances, m, x fastest.
    distance_m: Vec<f64>,
    /// One bit per grid point, in the order of `distance_m` (64 to a
    /// word): set where the point's distance exceeds the cell diagonal,
    /// d > 1.8 h, the test by which [`DistanceGrid::sample_near`] proves
    /// a cell free. A 64th of the distances' memory: the node pass's
    /// contact test of a node far from the obstacle (most of them, at
    /// every step) reads a bit that stays in cache, not a distance that
    /// does not.
    free_point: Vec<u64>,
    /// Where the positions proved free by six comparisons begin, m: below
    /// `[0]` or above `[1]` on some axis ([`DistanceGrid::sample_near`]).
    /// From the box of the points that are not free (lowest and highest
    /// coordinates; empty when every point is free): below it, or above
    /// it by more than a cell, a position lies in a cell whose first
    /// corner is free. The margins (a millionth of a cell) cover the
    /// rounding of the cell's index.
    free_outside_m: [[f64; 3]; 2],
    /// 1 / h, 1/m: the cell index found by a product for the free-cell
    /// test, before the exact quotient ([`DistanceGrid::sample_near`]).
    inverse_spacing_per_m: f64,
    /// Penetration depth beyond which a point is taken to be behind the surface.
    pub thickness_m: f64,
    /// Coulomb friction coefficient mu_f of this obstacle (0: frictionless).
    pub friction_coefficient: f64,
    /// The prescribed motion the obstacle moves with (None: it stands
    /// still); its grid is sampled in its rest frame.
    pub motion: Option<u32>,
}

impl DistanceGrid {
    /// Samples `obstacle` with spacing `h` over its bounding box grown by
    /// its thickness plus `margin` on every side. Only grid points within
    /// that band of some triangle are computed (each triangle visits the
    /// points of its own grown box and keeps the nearest); points farther
    /// than the band from every triangle hold +band, which is never contact.
    ///
    /// Refused, before anything is allocated, when the grid would hold more
    /// than [`MAX_GRID_POINTS`] points (an obstacle written in millimetres
    /// read as metres, or a tiny spacing): the message names the obstacle,
    /// its size and the spacing.
    pub fn build(obstacle: &Obstacle, h: f64, margin: f64) -> Result<DistanceGrid, MeshError> {
        DistanceGrid::build_pruned(obstacle, h, margin, true)
    }

    /// [`DistanceGrid::build`], passing over a triangle at a point whose
    /// distance to the triangle's plane already proves it no nearer than
    /// the point's nearest so far (`prune`; the same grid, to the bit:
    /// [`GridGeometry::fill_slice`]), or computing every pair.
    fn build_pruned(
        obstacle: &Obstacle,
        h: f64,
        margin: f64,
        prune: bool,
    ) -> Result<DistanceGrid, MeshError> {
        let band = obstacle.thickness + margin;
        let geometry = GridGeometry::around(obstacle, h, band)?;
        let tris = GridTriangle::all(obstacle, &geometry);
        // One z-slice of the grid per task: each keeps, per point, the
        // signed distance of its nearest triangle within the band.
        use rayon::prelude::*;
        let dims = geometry.dims;
        let slice = (dims[0] * dims[1]) as usize;
        let mut distance_m = vec![band; slice * dims[2] as usize];
        distance_m
            .par_chunks_mut(slice)
            .enumerate()
            .for_each(|(k, out)| geometry.fill_slice(k as u32, out, &tris, prune));
        let free_point = free_points(&distance_m, h);
        let free_outside_m = free_outside(geometry.origin_m, h, dims, &free_point);
        Ok(DistanceGrid {
            name: obstacle.name.clone(),
            origin_m: geometry.origin_m,
            spacing_m: h,
            dims,
            distance_m,
            free_point,
            free_outside_m,
            inverse_spacing_per_m: 1.0 / h,
            thickness_m: obstacle.thickness,
            friction_coefficient: 0.0,
            motion: None,
        })
    }

    /// Position of grid point (0, 0, 0), m.
    pub fn origin_m(&self) -> [f64; 3] {
        self.origin_m
    }

    /// Grid spacing h, m.
    pub fn spacing_m(&self) -> f64 {
        self.spacing_m
    }

    /// Points per axis.
    pub fn dims(&self) -> [u32; 3] {
        self.dims
    }

    /// Signed distances at the grid points, m, x fastest.
    pub fn distance_m(&self) -> &[f64] {
        &self.distance_m
    }

    fn index(&self, i: u32, j: u32, k: u32) -> usize {
        (i + self.dims[0] * (j + self.dims[1] * k)) as usize
    }

    fn at(&self, i: u32, j: u32, k: u32) -> f64 {
        self.distance_m[self.index(i, j, k)]
    }

    /// Whether grid point (i, j, k) is farther than the cell diagonal from
    /// the surface: `at(i, j, k) > 1.8 h`, read from the mask.
    #[inline(always)]
    fn free_at(&self, i: u32, j: u32, k: u32) -> bool {
        let p = self.index(i, j, k);
        self.free_point[p / 64] >> (p % 64) & 1 == 1
    }

    /// Whether `p` lies in a cell whose first corner is free, its cell
    /// found by the product s' = (p - origin) / h computed as (p - origin)
    /// times 1 / h, without the three divisions of the exact index: true
    /// only where the exact quotient s = fl((p - origin) / h) falls in the
    /// same cell, so that [`DistanceGrid::sample_near`] decides as with s
    /// alone. s' is within a few units in the last place of s (two
    /// roundings more), so the two floors agree wherever s' lies more than
    /// 1e-9 of a cell from every integer, far more than that; nearer one,
    /// or outside the grid, false (the exact path decides).
    #[inline(always)]
    fn free_by_product(&self, p: [f64; 3]) -> bool {
        const GUARD: f64 = 1e-9;
        let mut cell = [0u32; 3];
        for a in 0..3 {
            let s = (p[a] - self.origin_m[a]) * self.inverse_spacing_per_m;
            // In the grid's interior cells, away from their faces.
            if !(s > GUARD) || !(s < (self.dims[a] - 1) as f64 - GUARD) {
                return false;
            }
            let c = s as u32;
            let w = s - c as f64;
            if !(w > GUARD && w < 1.0 - GUARD) {
                return false;
            }
            cell[a] = c;
        }
        self.free_at(cell[0], cell[1], cell[2])
    }

    /// Trilinear signed distance and its gradient at `p`; `None` outside the grid.
    pub fn sample(&self, p: [f64; 3]) -> Option<(f64, [f64; 3])> {
        self.sample_impl(p, false)
    }

    /// As [`DistanceGrid::sample`], but `None` also where the grid proves
    /// the point at least a cell diagonal away from the surface (no contact).
    #[inline(always)]
    pub fn sample_near(&self, p: [f64; 3]) -> Option<(f64, [f64; 3])> {
        self.sample_impl(p, true)
    }

    #[inline(always)]
    fn sample_impl(&self, p: [f64; 3], near_only: bool) -> Option<(f64, [f64; 3])> {
        // Out of the box of the points that are not free: the cell's
        // first corner is free (see `free_outside_m`).
        if near_only {
            let [below, above] = self.free_outside_m;
            for a in 0..3 {
                if p[a] < below[a] || p[a] > above[a] {
                    return None;
                }
            }
            if self.free_by_product(p) {
                return None;
            }
        }
        let mut cell = [0u32; 3];
        let mut w = [0.0; 3];
        for a in 0..3 {
            let s = (p[a] - self.origin_m[a]) / self.spacing_m;
            if !(s >= 0.0) || s >= (self.dims[a] - 1) as f64 {
                return None;
            }
            // s >= 0 here, so truncation is floor (without a libm call).
            let c = (s as u32).min(self.dims[a] - 2);
            cell[a] = c;
            w[a] = s - c as f64;
        }
        let [i, j, k] = cell;
        // The signed distance is 1-Lipschitz, so a corner farther than the
        // cell diagonal from the surface proves the whole cell free: no
        // contact, and no need of the other seven corners (most samples).
        if near_only && self.free_at(i, j, k) {
            return None;
        }
        let c = |di: u32, dj: u32, dk: u32| self.at(i + di, j + dj, k + dk);
        let (wx, wy, wz) = (w[0], w[1], w[2]);
        let lerp = |a: f64, b: f64, t: f64| a + (b - a) * t;
        let c00 = lerp(c(0, 0, 0), c(1, 0, 0), wx);
        let c10 = lerp(c(0, 1, 0), c(1, 1, 0), wx);
        let c01 = lerp(c(0, 0, 1), c(1, 0, 1), wx);
        let c11 = lerp(c(0, 1, 1), c(1, 1, 1), wx);
        let c0 = lerp(c00, c10, wy);
        let c1 = lerp(c01, c11, wy);
        let d = lerp(c0, c1, wz);
        // Gradient of the trilinear interpolant.
        let gx = lerp(
            lerp(c(1, 0, 0) - c(0, 0, 0), c(1, 1, 0) - c(0, 1, 0), wy),
            lerp(c(1, 0, 1) - c(0, 0, 1), c(1, 1, 1) - c(0, 1, 1), wy),
            wz,
        );
        let gy = lerp(c10 - c00, c11 - c01, wz);
        let gz = c1 - c0;
        let inv_h = 1.0 / self.spacing_m;
        Some((d, [gx * inv_h, gy * inv_h, gz * inv_h]))
    }

    /// The penalty force on a node at `p` with contact stiffness `k` (N/m),
    /// and the penalty energy 1/2 k d^2. Zero when not penetrating.
    #[inline(always)]
    pub fn penalty_force(&self, p: [f64; 3], k: f64) -> ([f64; 3], f64) {
        match self.sample_near(p) {
            Some((d, g)) if d < 0.0 && d > -self.thickness_m => {
                let len = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
                if len == 0.0 {
                    return ([0.0; 3], 0.0);
                }
                let s = -d * k / len;
                ([g[0] * s, g[1] * s, g[2] * s], 0.5 * k * d * d)
            }
            _ => ([0.0; 3], 0.0),
        }
    }
}

impl DistanceGrid {
    /// The Coulomb friction force on a node at position `p` with
    /// displacement `u` and contact stiffness `k` (normal and tangential),
    /// updating its stick anchor `anchor` (NaN when not in contact; see the
    /// module doc for the law). Zero, and the anchor forgotten, when the node
    /// does not penetrate or the obstacle is frictionless.
    pub fn friction_force(
        &self,
        p: [f64; 3],
        u: [f64; 3],
        k: f64,
        anchor: &mut [f64; 3],
    ) -> [f64; 3] {
        let mu = self.friction_coefficient;
        let contact = match self.sample_near(p) {
            Some((d, g)) if mu > 0.0 && d < 0.0 && d > -self.thickness_m => {
                let len = dot(g, g).sqrt();
                (len > 0.0).then(|| (-d * k, [g[0] / len, g[1] / len, g[2] / len]))
            }
            _ => None,
        };
        let Some((f_n, n)) = contact else {
            *anchor = [f64::NAN; 3];
            return [0.0; 3];
        };
        if anchor[0].is_nan() {
            *anchor = u;
        }
        let r = sub(u, *anchor);
        let rn = dot(r, n);
        let s = [r[0] - rn * n[0], r[1] - rn * n[1], r[2] - rn * n[2]];
        let slip = dot(s, s).sqrt();
        let cap = mu * f_n;
        if k * slip <= cap {
            return [-k * s[0], -k * s[1], -k * s[2]];
        }
        let t = [s[0] / slip, s[1] / slip, s[2] / slip];
        let back = cap / k;
        *anchor = [u[0] - back * t[0], u[1] - back * t[1], u[2] - back * t[2]];
        [-cap * t[0], -cap * t[1], -cap * t[2]]
    }
}

/// The mask of [`DistanceGrid::free_point`]: bit p set where
/// `distance_m[p] > FREE_DIAGONALS * h` (a NaN distance is not free).
fn free_points(distance_m: &[f64], h: f64) -> Vec<u64> {
    let limit = FREE_DIAGONALS * h;
    distance_m
        .chunks(64)
        .map(|word| {
            word.iter()
                .enumerate()
                .fold(0u64, |bits, (b, &d)| bits | (u64::from(d > limit) << b))
        })
        .collect()
}

/// [`DistanceGrid::free_outside_m`] of a grid (point (0, 0, 0) at
/// `origin_m`, spacing `h`, `dims` points) with the mask `free_point`: the
/// box of the points whose bit is clear, less a millionth of a cell below,
/// plus a cell and a millionth above.
fn free_outside(origin_m: [f64; 3], h: f64, dims: [u32; 3], free_point: &[u64]) -> [[f64; 3]; 2] {
    let [nx, ny, nz] = dims.map(|d| d as usize);
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in 0..nx * ny * nz {
        if free_point[p / 64] >> (p % 64) & 1 == 1 {
            continue;
        }
        let index = [p % nx, (p / nx) % ny, p / (nx * ny)];
        for a in 0..3 {
            let x = origin_m[a] + h * index[a] as f64;
            lo[a] = lo[a].min(x);
            hi[a] = hi[a].max(x);
        }
    }
    [lo.map(|x| x - 1e-6 * h), hi.map(|x| x + 1.000001 * h)]
}

/// A cell whose first corner lies farther than this many spacings from
/// the surface is free of it: the cell's diagonal is sqrt(3) h < 1.8 h,
/// and the signed distance is 1-Lipschitz.
const FREE_DIAGONALS: f64 = 1.8;

/// Where the points of a distance grid lie, and how far from a triangle a
/// point's distance is computed.
struct GridGeometry {
    /// Position of grid point (0, 0, 0), m.
    origin_m: [f64; 3],
    /// Grid spacing h, m.
    spacing_m: f64,
    /// Points per axis.
    dims: [u32; 3],
    /// The band: thickness plus margin, m.
    band_m: f64,
}

impl GridGeometry {
    /// The grid of spacing `h` over the obstacle's bounding box grown by
    /// `band` on every side; refused when it would hold more than
    /// [`MAX_GRID_POINTS`] points.
    fn around(obstacle: &Obstacle, h: f64, band: f64) -> Result<GridGeometry, MeshError> {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for v in &obstacle.vertices {
            for i in 0..3 {
                lo[i] = lo[i].min(v[i]);
                hi[i] = hi[i].max(v[i]);
            }
        }
        let mut points = 1.0;
        for i in 0..3 {
            lo[i] -= band;
            hi[i] += band;
            points *= ((hi[i] - lo[i]) / h).ceil().max(1.0) + 1.0;
        }
        if !(points <= MAX_GRID_POINTS as f64) {
            return Err(MeshError::Invalid {
                file: obstacle.name.clone(),
                message: format!(
                    "obstacle '{}' spans {:.3} x {:.3} x {:.3} m: its distance grid at {} m spacing \
                     would hold {points:.2e} points (at most {MAX_GRID_POINTS:.0e}); are its \
                     coordinates in metres? (or raise contact.grid_spacing_m)",
                    obstacle.name,
                    hi[0] - lo[0] - 2.0 * band,
                    hi[1] - lo[1] - 2.0 * band,
                    hi[2] - lo[2] - 2.0 * band,
                    h
                ),
            });
        }
        let mut dims = [0u32; 3];
        for i in 0..3 {
            dims[i] = (((hi[i] - lo[i]) / h).ceil() as u32).max(1) + 1;
        }
        Ok(GridGeometry {
            origin_m: lo,
            spacing_m: h,
            dims,
            band_m: band,
        })
    }

    /// The signed distances of z-slice `k` (`out`, x fastest) from the
    /// triangles that reach it: per point, that of the nearest triangle
    /// within the band, negative behind it (but not beside an open border);
    /// points out of every triangle's band keep what `out` holds.
    ///
    /// With `prune`, a triangle is passed over at a point whose squared
    /// distance to the triangle's plane, (p - a) . n squared, exceeds the
    /// point's bound (the nearest squared distance so far, or the band's)
    /// by a relative 1e-9: the distance to a triangle is at least that to
    /// its plane, so the closest point, computed, would have been refused
    /// by the comparisons below (their rounding is some 1e-16 of the
    /// values). Most pairs of a triangle's box are such; the result is
    /// the same to the bit.
    fn fill_slice(&self, k: u32, out: &mut [f64], tris: &[GridTriangle], prune: bool) {
        let (lo, h, dims, band) = (self.origin_m, self.spacing_m, self.dims, self.band_m);
        let band2 = band * band;
        let mut best2 = vec![f64::INFINITY; out.len()];
        for t in tris
            .iter()
            .filter(|t| t.range[2][0] <= k && k <= t.range[2][1])
        {
            for j in t.range[1][0]..=t.range[1][1] {
                for i in t.range[0][0]..=t.range[0][1] {
                    let p = [
                        lo[0] + h * i as f64,
                        lo[1] + h * j as f64,
                        lo[2] + h * k as f64,
                    ];
                    let idx = (i + dims[0] * j) as usize;
                    if prune {
                        let plane = dot(sub(p, t.a), t.normal);
                        let bound = best2[idx].min(band2);
                        if plane * plane > bound * (1.0 + 1e-9) + 1e-24 {
                            continue;
                        }
                    }
                    let q = crate::mesh::obstacle::closest_point_on_triangle(p, t.a, t.b, t.c);
                    let d = sub(p, q);
                    let d2 = dot(d, d);
                    if d2 < best2[idx] && d2 <= band2 {
                        best2[idx] = d2;
                        let behind = dot(d, t.normal) < 0.0
                            && !crate::mesh::obstacle::on_open_edge(q, t.a, t.b, t.c, t.open);
                        let sign = if behind { -1.0 } else { 1.0 };
                        out[idx] = sign * d2.sqrt();
                    }
                }
            }
        }
    }
}

/// A triangle of an obstacle with its unit normal and the grid ranges it
/// touches.
struct GridTriangle {
    a: [f64; 3],
    b: [f64; 3],
    c: [f64; 3],
    normal: [f64; 3],
    /// Its edges on the sheet's open border (see
    /// [`crate::mesh::obstacle`]: beside the border is outside).
    open: [bool; 3],
    /// Per axis, the first and last grid index within the band of the
    /// triangle's bounding box.
    range: [[u32; 2]; 3],
}

impl GridTriangle {
    /// The obstacle's triangles on `grid`, without those of zero area.
    fn all(obstacle: &Obstacle, grid: &GridGeometry) -> Vec<GridTriangle> {
        let (lo, h, dims, band) = (grid.origin_m, grid.spacing_m, grid.dims, grid.band_m);
        let mut tris = Vec::with_capacity(obstacle.triangles.len());
        for (t, open) in obstacle.triangles.iter().zip(obstacle.open_edges()) {
            let a = obstacle.vertices[t[0] as usize];
            let b = obstacle.vertices[t[1] as usize];
            let c = obstacle.vertices[t[2] as usize];
            let normal = cross(sub(b, a), sub(c, a));
            let len = dot(normal, normal).sqrt();
            if len == 0.0 {
                continue;
            }
            let mut range = [[0u32; 2]; 3];
            for i in 0..3 {
                let tmin = a[i].min(b[i]).min(c[i]) - band;
                let tmax = a[i].max(b[i]).max(c[i]) + band;
                range[i] = [
                    ((tmin - lo[i]) / h).floor().max(0.0) as u32,
                    (((tmax - lo[i]) / h).ceil().max(0.0) as u32).min(dims[i] - 1),
                ];
            }
            tris.push(GridTriangle {
                a,
                b,
                c,
                normal: [normal[0] / len, normal[1] / len, normal[2] / len],
                open,
                range,
            });
        }
        tris
    }
}

/// An obstacle's forces where it stands now: at its rest position
/// (`pose` None), or moved by the rigid `pose`, its grid then sampled at
/// the node's rest-frame position X_o = R^T (x - c - d) + c and the forces
/// turned back with R. For friction the node's displacement is taken in the
/// obstacle's frame too, u_o = X_o - X (X its reference position), so that
/// the stick anchors follow the obstacle: a node that moves with it does
/// not slip.
impl DistanceGrid {
    /// [`DistanceGrid::penalty_force`] with the obstacle at `pose`.
    #[inline(always)]
    pub fn penalty_force_at(
        &self,
        pose: Option<&RigidPose>,
        p: [f64; 3],
        k: f64,
    ) -> ([f64; 3], f64) {
        match pose {
            None => self.penalty_force(p, k),
            Some(pose) => {
                let (f, e) = self.penalty_force(pose.to_rest(p), k);
                (pose.rotate(f), e)
            }
        }
    }

    /// [`DistanceGrid::friction_force`] with the obstacle at `pose`, for a
    /// node at `p` with reference position `x0` and displacement `u`.
    #[inline]
    pub fn friction_force_at(
        &self,
        pose: Option<&RigidPose>,
        p: [f64; 3],
        x0: [f64; 3],
        u: [f64; 3],
        k: f64,
        anchor: &mut [f64; 3],
    ) -> [f64; 3] {
        match pose {
            None => self.friction_force(p, u, k, anchor),
            Some(pose) => {
                let rest = pose.to_rest(p);
                let u_o = [rest[0] - x0[0], rest[1] - x0[1], rest[2] - x0[2]];
                pose.rotate(self.friction_force(rest, u_o, k, anchor))
            }
        }
    }
}

/// Per-node contact stiffness k_c = factor * m / dt^2, N/m.
pub fn contact_stiffness(mass: f64, dt: f64, factor: f64) -> f64 {
    factor * mass / (dt * dt)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 2 x 2 cm square in the plane z = 0, facing +z.
    fn floor() -> Obstacle {
        Obstacle {
            name: "floor".into(),
            vertices: vec![
                [-0.01, -0.01, 0.0],
                [0.01, -0.01, 0.0],
                [0.01, 0.01, 0.0],
                [-0.01, 0.01, 0.0],
            ],
            triangles: vec![[0, 1, 2], [0, 2, 3]],
            thickness: 0.005,
        }
    }

    #[test]
    fn an_obstacle_in_millimetres_is_refused_before_its_grid_is_allocated() {
        let mut o = floor();
        for v in &mut o.vertices {
            for c in v.iter_mut() {
                *c *= 1000.0;
            }
        }
        let e = DistanceGrid::build(&o, 0.002, 0.004)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("obstacle 'floor' spans 20.000 x 20.000 x 0.000 m")
                && e.contains("in metres")
                && e.contains("contact.grid_spacing_m"),
            "{e}"
        );
    }

    #[test]
    fn grid_reproduces_a_plane() {
        let o = floor();
        let g = DistanceGrid::build(&o, 0.001, 0.001).unwrap();
        let (d, n) = g.sample([0.0012, -0.0031, 0.0023]).unwrap();
        assert!((d - 0.0023).abs() < 1e-9, "{d}");
        assert!((n[2] - 1.0).abs() < 1e-6 && n[0].abs() < 1e-6);
        let (f, e) = g.penalty_force([0.0, 0.0, -0.001], 100.0);
        assert!((f[2] - 0.1).abs() < 1e-9 && e > 0.0);
        let (f, _) = g.penalty_force([0.0, 0.0, 0.001], 100.0);
        assert_eq!(f, [0.0; 3]);
        assert!(g.sample([1.0, 0.0, 0.0]).is_none());
    }

    /// Past the open border of a sheet, on either side of its plane, is
    /// outside: no grid cell there reads a penetration (before, the plane's
    /// sign, extended past the border, read up to a thickness deep, and the
    /// cells straddling that plane interpolated between the two signs).
    #[test]
    fn beside_an_open_border_is_outside() {
        let o = floor();
        let g = DistanceGrid::build(&o, 0.002, 0.004).unwrap();
        let mut seen = 0;
        for i in 0..40 {
            for k in 0..40 {
                // x from just past the border (x = 0.01) out to the band,
                // z from 8 mm below the plane to 8 mm above.
                let p = [
                    0.0101 + 0.0001 * i as f64 * 1.7,
                    0.003,
                    -0.008 + 0.0004 * k as f64,
                ];
                if let Some((d, _)) = g.sample(p) {
                    seen += 1;
                    assert!(d > 0.0, "{p:?}: {d}");
                    assert_eq!(g.penalty_force(p, 100.0).0, [0.0; 3]);
                }
            }
        }
        assert!(seen > 1000, "{seen}");
        // Behind the sheet, well inside the border, is still contact.
        let (d, _) = g.sample([0.0, 0.0, -0.002]).unwrap();
        assert!((d + 0.002).abs() < 1e-9, "{d}");
    }

    /// The mask of free points says what the distances say, point by
    /// point, on a grid whose band reaches past 1.8 h (so that it holds
    /// free points and near ones), and with a NaN distance (not free).
    #[test]
    fn the_free_point_mask_reads_as_the_distances() {
        let o = floor();
        let h = 0.001;
        let mut g = DistanceGrid::build(&o, h, 0.004).unwrap();
        g.distance_m[70] = f64::NAN;
        g.free_point = free_points(&g.distance_m, h);
        g.free_outside_m = free_outside(g.origin_m, h, g.dims, &g.free_point);
        let [nx, ny, nz] = g.dims();
        let (mut free, mut near) = (0, 0);
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    let d = g.at(i, j, k);
                    assert_eq!(g.free_at(i, j, k), d > 1.8 * h, "({i}, {j}, {k}): {d}");
                    if d > 1.8 * h {
                        free += 1;
                    } else {
                        near += 1;
                    }
                }
            }
        }
        assert!(free > 1000 && near > 1000, "{free} free, {near} near");
        assert!(!g.free_at(70 % nx, (70 / nx) % ny, 70 / (nx * ny)));
        // And a sample in a free cell is none, one beside the plane some.
        assert!(g.sample_near([0.0, 0.0, 0.004]).is_none());
        assert!(g.sample([0.0, 0.0, 0.004]).is_some());
        assert!(g.sample_near([0.0, 0.0, 0.0005]).is_some());
    }

    /// Passing over the triangles that their planes prove farther (what
    /// `build` does) leaves every distance of the default tongue's
    /// obstacles' grids as computing every pair gives it, to the bit.
    #[test]
    fn the_pruned_grids_are_the_full_computations_to_the_bit() {
        let tongue = crate::mesh::tongue::generate(crate::mesh::tongue::Resolution::Coarse);
        assert!(tongue.obstacles.len() >= 4);
        for o in &tongue.obstacles {
            let h = 0.002;
            let pruned = DistanceGrid::build_pruned(o, h, 2.0 * h, true).unwrap();
            let full = DistanceGrid::build_pruned(o, h, 2.0 * h, false).unwrap();
            assert_eq!(pruned.dims, full.dims, "{}", o.name);
            let near = full.distance_m.iter().filter(|d| d.abs() < 0.01).count();
            assert!(near > 1000, "{}: {near} points within 1 cm", o.name);
            for (p, (a, b)) in pruned.distance_m.iter().zip(&full.distance_m).enumerate() {
                assert_eq!(
                    a.to_bits(),
                    b.to_bits(),
                    "{} point {p}: {a} against {b}",
                    o.name
                );
            }
            assert_eq!(pruned.free_point, full.free_point);
        }
    }

    /// The box test of `sample_near` and its cell found by a product
    /// decide as the mask alone would with the exact quotient, at points
    /// all over and around the default obstacles' grids, on grid planes
    /// and a few units in the last place off them, on the box's faces and
    /// a cell above them (and each passes over a good share of them).
    #[test]
    fn the_near_box_and_the_product_decide_as_the_mask() {
        let tongue = crate::mesh::tongue::generate(crate::mesh::tongue::Resolution::Coarse);
        let h = 0.002;
        let mut boxed = 0;
        let mut by_product = 0;
        let mut seen = 0;
        for o in &tongue.obstacles {
            let g = DistanceGrid::build(o, h, 2.0 * h).unwrap();
            // The mask's decision without the box: out of the grid or a
            // free first corner, none; else the trilinear sample.
            let by_mask = |p: [f64; 3]| -> Option<(f64, [f64; 3])> {
                let mut cell = [0u32; 3];
                for a in 0..3 {
                    let s = (p[a] - g.origin_m[a]) / g.spacing_m;
                    if !(s >= 0.0) || s >= (g.dims[a] - 1) as f64 {
                        return None;
                    }
                    cell[a] = (s as u32).min(g.dims[a] - 2);
                }
                if g.free_at(cell[0], cell[1], cell[2]) {
                    return None;
                }
                g.sample(p)
            };
            // The box of the points that are not free.
            let [lo, hi] = g.free_outside_m;
            let (lo, hi) = (lo.map(|x| x + 1e-6 * h), hi.map(|x| x - 1.000001 * h));
            let mut state = 0x2545_f491_4f6c_dd1du64;
            let mut next = || {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                (state >> 11) as f64 / (1u64 << 53) as f64
            };
            for n in 0..60_000 {
                let p: [f64; 3] = std::array::from_fn(|a| {
                    let (a0, a1) = (g.origin_m[a], g.origin_m[a] + h * (g.dims[a] - 1) as f64);
                    let x = a0 - 0.01 + (a1 - a0 + 0.02) * next();
                    // Three points in eight on a grid plane, a few units
                    // in the last place off one, or a box face.
                    let plane = a0 + h * ((x - a0) / h).round();
                    match n % 8 {
                        0 => plane,
                        1 => [lo[a], hi[a], hi[a] + h][n / 8 % 3],
                        2 => {
                            let ulps = (n / 8 % 9) as i64 - 4;
                            f64::from_bits((plane.to_bits() as i64 + ulps) as u64)
                        }
                        _ => x,
                    }
                });
                let inside = (0..3).all(|a| p[a] >= lo[a] && p[a] <= hi[a] + h);
                boxed += usize::from(!inside);
                by_product += usize::from(inside && g.free_by_product(p));
                seen += 1;
                let (a, b) = (g.sample_near(p), by_mask(p));
                assert_eq!(
                    a.map(|(d, n)| (d.to_bits(), n.map(f64::to_bits))),
                    b.map(|(d, n)| (d.to_bits(), n.map(f64::to_bits))),
                    "{} at {p:?}",
                    o.name
                );
            }
        }
        assert!(
            boxed > seen / 5 && boxed < seen,
            "{boxed} of {seen} outside the boxes"
        );
        assert!(
            by_product > seen / 20,
            "{by_product} of {seen} proved free by the product"
        );
    }

    #[test]
    fn friction_sticks_below_the_cap_and_slides_above_it() {
        let o = floor();
        let mut g = DistanceGrid::build(&o, 0.001, 0.001).unwrap();
        let k = 100.0;
        let mut a = [f64::NAN; 3];
        // Frictionless: nothing, and no anchor.
        let f = g.friction_force([0.0, 0.0, -0.001], [0.0, 0.0, -0.001], k, &mut a);
        assert_eq!(f, [0.0; 3]);
        assert!(a[0].is_nan());
        g.friction_coefficient = 0.5;
        // Contact begins at u = (0, 0, -1 mm): f_n = 0.1 N, cap 0.05 N.
        let u0 = [0.0, 0.0, -0.001];
        assert_eq!(g.friction_force(u0, u0, k, &mut a), [0.0; 3]);
        assert_eq!(a, u0);
        // Slip of 0.3 mm in x: trial 0.03 N < cap, stick (spring force).
        let u1 = [0.0003, 0.0, -0.001];
        let f = g.friction_force(u1, u1, k, &mut a);
        assert!(
            (f[0] + 0.03).abs() < 1e-12 && f[1] == 0.0 && f[2].abs() < 1e-12,
            "{f:?}"
        );
        assert_eq!(a, u0);
        // 2 mm: trial 0.2 N > cap: slides, force -cap along the slip, anchor
        // dragged to 0.5 mm behind the node.
        let u2 = [0.002, 0.0, -0.001];
        let f = g.friction_force(u2, u2, k, &mut a);
        assert!((f[0] + 0.05).abs() < 1e-12, "{f:?}");
        assert!((a[0] - 0.0015).abs() < 1e-12);
        // Out of contact: the anchor is forgotten.
        let u3 = [0.002, 0.0, 0.001];
        assert_eq!(g.friction_force(u3, u3, k, &mut a), [0.0; 3]);
        assert!(a[0].is_nan());
    }
}
