//! Random sequential addition of non-overlapping spheres (discs) in a box region: the packer
//! behind `kind = "random"` particle groups and behind pouring sources.
//!
//! A cell grid of side `2 r_max` (or larger, to cover the obstacles) keeps each overlap test
//! O(1), so placing N particles is O(N). Obstacles (particles already in the model near the
//! region) block placements like placed particles do.

use crate::data::SizeDistribution;
use crate::math::{Linear, Space};
use rand::RngExt;

/// Largest number of grid cells a packer allocates.
const MAX_CELLS: usize = 50_000_000;

/// Places non-overlapping spheres in the box [`lo`, `hi`], centres kept one radius inside.
pub struct Packer<S: Space> {
    lo: S::V,
    hi: S::V,
    cell: f64,
    nc: [usize; 3],
    grid: Vec<Vec<u32>>,
    /// obstacles first, then the placed spheres: centre [m] and radius [m]
    spheres: Vec<(S::V, f64)>,
    obstacles: usize,
}

impl<S: Space> Packer<S> {
    /// A packer for radii up to `r_max` [m] in [`lo`, `hi`] [m], around `obstacles` (centre,
    /// radius) that lie within `r_max` plus their radius of the region. `None` when the region
    /// is narrower than one diameter on an axis or would need too many cells.
    pub fn new(lo: S::V, hi: S::V, r_max: f64, obstacles: &[(S::V, f64)]) -> Option<Self> {
        let r_obst = obstacles.iter().map(|o| o.1).fold(0.0, f64::max);
        let cell = (2.0 * r_max).max(r_max + r_obst);
        let mut nc = [1usize; 3];
        for (k, n) in nc.iter_mut().enumerate().take(S::DIM) {
            let l = S::get(&hi, k) - S::get(&lo, k);
            if l.is_nan() || l < 2.0 * r_max {
                return None;
            }
            *n = ((l / cell).ceil() as usize).max(1);
        }
        let total = nc.iter().try_fold(1usize, |a, &b| a.checked_mul(b))?;
        if total > MAX_CELLS {
            return None;
        }
        let mut p = Self {
            lo,
            hi,
            cell,
            nc,
            grid: vec![Vec::new(); total],
            spheres: Vec::with_capacity(obstacles.len()),
            obstacles: obstacles.len(),
        };
        for &(x, r) in obstacles {
            p.insert(x, r);
        }
        Some(p)
    }

    /// Grid cell of `x`, clamped into the grid (an obstacle just outside the region lands in
    /// the border cell, whose neighbourhood still covers it).
    fn cell_of(&self, x: &S::V) -> [usize; 3] {
        let mut c = [0usize; 3];
        for (k, ck) in c.iter_mut().enumerate().take(S::DIM) {
            let q = ((S::get(x, k) - S::get(&self.lo, k)) / self.cell).floor();
            *ck = q.clamp(0.0, (self.nc[k] - 1) as f64) as usize;
        }
        c
    }

    fn index(&self, c: [usize; 3]) -> usize {
        let mut idx = 0usize;
        for k in (0..3).rev() {
            idx = idx * self.nc[k] + c[k];
        }
        idx
    }

    fn insert(&mut self, x: S::V, r: f64) {
        let idx = self.index(self.cell_of(&x));
        self.grid[idx].push(self.spheres.len() as u32);
        self.spheres.push((x, r));
    }

    /// True when a sphere of radius `r` at `x` overlaps no obstacle and no placed sphere.
    fn free(&self, x: S::V, r: f64) -> bool {
        let c = self.cell_of(&x);
        for dz in -1i64..=1 {
            if S::DIM == 2 && dz != 0 {
                continue;
            }
            for dy in -1i64..=1 {
                for dx in -1i64..=1 {
                    let d = [dx, dy, dz];
                    let mut q = [0usize; 3];
                    let mut inside = true;
                    for k in 0..3 {
                        let v = c[k] as i64 + d[k];
                        inside &= v >= 0 && v < self.nc[k] as i64;
                        q[k] = v.max(0) as usize;
                    }
                    if !inside {
                        continue;
                    }
                    for &o in &self.grid[self.index(q)] {
                        let (p, rp) = self.spheres[o as usize];
                        let s = r + rp;
                        if (p - x).norm2() < s * s {
                            return false;
                        }
                    }
                }
            }
        }
        true
    }

    /// Tries up to `attempts` random centres for a sphere of radius `r` [m] (≤ `r_max`); the
    /// first that is free and that `accept` takes (a wall check, say) is placed and returned.
    pub fn try_place(
        &mut self,
        r: f64,
        rng: &mut rand_chacha::ChaCha8Rng,
        attempts: usize,
        accept: impl Fn(S::V) -> bool,
    ) -> Option<S::V> {
        for _ in 0..attempts {
            let mut x = S::V::zero();
            for k in 0..S::DIM {
                let (a, b) = (S::get(&self.lo, k) + r, S::get(&self.hi, k) - r);
                *S::get_mut(&mut x, k) = if b > a { rng.random_range(a..=b) } else { a };
            }
            if self.free(x, r) && accept(x) {
                self.insert(x, r);
                return Some(x);
            }
        }
        None
    }

    /// The spheres placed so far (obstacles excluded): centre [m], radius [m].
    pub fn placed(&self) -> &[(S::V, f64)] {
        &self.spheres[self.obstacles..]
    }
}

/// Random sequential addition of `count` non-overlapping spheres (discs) with radii drawn
/// from `dist` inside the box [`lo`, `hi`] (centres kept one radius inside). Returns the placed
/// count on failure. (Large grains are placed as they come, so a wide distribution in a tight
/// region may fail where a largest-first order would not.)
pub fn random_packing<S: Space>(
    lo: S::V,
    hi: S::V,
    count: usize,
    dist: &SizeDistribution,
    rng: &mut rand_chacha::ChaCha8Rng,
) -> Result<Vec<(S::V, f64)>, usize> {
    packing_with::<S>(lo, hi, count, dist, rng, |_, _| true)
}

/// [`random_packing`] in `region` (whose bounding box is [`lo`, `hi`]): only spheres wholly
/// inside the region are placed (see [`crate::features::Region`]).
pub fn random_packing_in<S: Space>(
    region: &crate::features::Region,
    (lo, hi): (S::V, S::V),
    count: usize,
    dist: &SizeDistribution,
    rng: &mut rand_chacha::ChaCha8Rng,
) -> Result<Vec<(S::V, f64)>, usize> {
    packing_with::<S>(lo, hi, count, dist, rng, |x, r| {
        region.contains_sphere(S::to_3(x), r)
    })
}

/// Random sequential addition in [`lo`, `hi`] of spheres that `accept` (centre [m], radius
/// [m]) takes.
fn packing_with<S: Space>(
    lo: S::V,
    hi: S::V,
    count: usize,
    dist: &SizeDistribution,
    rng: &mut rand_chacha::ChaCha8Rng,
    accept: impl Fn(S::V, f64) -> bool,
) -> Result<Vec<(S::V, f64)>, usize> {
    let (_, r1) = dist.bounds();
    let mut packer = Packer::<S>::new(lo, hi, r1, &[]).ok_or(0usize)?;
    let max_attempts = 200 * count + 10_000;
    let mut attempts = 0;
    while packer.placed().len() < count {
        attempts += 1;
        if attempts > max_attempts {
            return Err(packer.placed().len());
        }
        let r = dist.sample(rng);
        packer.try_place(r, rng, 1, |x| accept(x, r));
    }
    Ok(packer.placed().to_vec())
}
