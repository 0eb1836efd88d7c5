//! Particle size distributions for generated particles (random packings; insertion later).
//!
//! Radii are drawn from the scene's seeded generator, so a scene gives the same particles
//! every time. Sieve tables are given as mass fractions per size class (as a sieve analysis
//! reports them) and converted to number probabilities `p_i ∝ f_i / r_i³` (`/ r_i²` for 2-D
//! discs of equal thickness).

use rand::RngExt;
use rand_distr::Distribution;
use serde::Deserialize;

/// A size distribution of radii [m].
#[derive(Clone, Debug, PartialEq)]
pub enum SizeDistribution {
    /// one radius [m]
    Mono(f64),
    /// uniform in [min, max] [m]
    Uniform {
        /// smallest radius [m]
        min: f64,
        /// largest radius [m]
        max: f64,
    },
    /// normal, truncated to [min, max] by redrawing [m]
    Normal {
        /// mean radius [m]
        mean: f64,
        /// standard deviation [m]
        std: f64,
        /// smallest radius [m]
        min: f64,
        /// largest radius [m]
        max: f64,
    },
    /// log-normal (ln r normal), truncated to [min, max] by redrawing [m]
    LogNormal {
        /// median radius [m]
        median: f64,
        /// standard deviation of ln r [-]
        sigma: f64,
        /// smallest radius [m]
        min: f64,
        /// largest radius [m]
        max: f64,
    },
    /// discrete size classes with number probabilities (from mass fractions)
    Sieve {
        /// class radii [m]
        radii: Vec<f64>,
        /// cumulative number probabilities [-], last = 1
        cumulative: Vec<f64>,
    },
}

/// A size distribution as written in a scene (`distribution = { kind = "normal", … }`).
#[derive(Clone, Debug, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum DistributionSection {
    /// uniform radii [m]
    Uniform {
        /// smallest radius [m]
        min: f64,
        /// largest radius [m]
        max: f64,
    },
    /// normal radii [m], truncated to mean ± 3 std unless min/max are given
    Normal {
        /// mean radius [m]
        mean: f64,
        /// standard deviation [m]
        std: f64,
        /// smallest radius [m]
        min: Option<f64>,
        /// largest radius [m]
        max: Option<f64>,
    },
    /// log-normal radii, truncated to median · exp(±3σ) unless min/max are given
    Lognormal {
        /// median radius [m]
        median: f64,
        /// standard deviation of ln r [-]
        sigma: f64,
        /// smallest radius [m]
        min: Option<f64>,
        /// largest radius [m]
        max: Option<f64>,
    },
    /// sieve table: class radii [m] and their mass fractions [-]
    Sieve {
        /// class radii [m]
        radii: Vec<f64>,
        /// mass fraction of each class [-] (normalised here)
        mass_fractions: Vec<f64>,
    },
}

impl DistributionSection {
    /// Checks the values and builds the distribution; `dim` is 2 or 3. Errors name the key
    /// (relative to the distribution table) and the reason.
    pub fn build(&self, dim: usize) -> Result<SizeDistribution, (String, String)> {
        let pos = |k: &str, x: f64| -> Result<f64, (String, String)> {
            if x.is_finite() && x > 0.0 {
                Ok(x)
            } else {
                Err((k.into(), format!("must be > 0 (got {x})")))
            }
        };
        let ordered = |lo: f64, hi: f64| -> Result<(), (String, String)> {
            if hi > lo {
                Ok(())
            } else {
                Err(("max".into(), format!("must exceed min ({hi} ≤ {lo})")))
            }
        };
        Ok(match self {
            DistributionSection::Uniform { min, max } => {
                let (a, b) = (pos("min", *min)?, pos("max", *max)?);
                ordered(a, b)?;
                SizeDistribution::Uniform { min: a, max: b }
            }
            DistributionSection::Normal {
                mean,
                std,
                min,
                max,
            } => {
                let (m, s) = (pos("mean", *mean)?, pos("std", *std)?);
                let lo = pos("min", min.unwrap_or((m - 3.0 * s).max(0.01 * m)))?;
                let hi = pos("max", max.unwrap_or(m + 3.0 * s))?;
                ordered(lo, hi)?;
                SizeDistribution::Normal {
                    mean: m,
                    std: s,
                    min: lo,
                    max: hi,
                }
            }
            DistributionSection::Lognormal {
                median,
                sigma,
                min,
                max,
            } => {
                let (m, s) = (pos("median", *median)?, pos("sigma", *sigma)?);
                let lo = pos("min", min.unwrap_or(m * (-3.0 * s).exp()))?;
                let hi = pos("max", max.unwrap_or(m * (3.0 * s).exp()))?;
                ordered(lo, hi)?;
                SizeDistribution::LogNormal {
                    median: m,
                    sigma: s,
                    min: lo,
                    max: hi,
                }
            }
            DistributionSection::Sieve {
                radii,
                mass_fractions,
            } => {
                if radii.is_empty() || radii.len() != mass_fractions.len() {
                    return Err((
                        "mass_fractions".into(),
                        format!(
                            "needs one fraction per radius ({} radii, {} fractions)",
                            radii.len(),
                            mass_fractions.len()
                        ),
                    ));
                }
                let mut weights = Vec::with_capacity(radii.len());
                for (r, f) in radii.iter().zip(mass_fractions) {
                    let r = pos("radii", *r)?;
                    if !(f.is_finite() && *f >= 0.0) {
                        return Err(("mass_fractions".into(), format!("must be ≥ 0 (got {f})")));
                    }
                    weights.push(f / r.powi(dim as i32));
                }
                let total: f64 = weights.iter().sum();
                if total <= 0.0 {
                    return Err(("mass_fractions".into(), "must not all be zero".into()));
                }
                let mut acc = 0.0;
                let cumulative = weights
                    .iter()
                    .map(|w| {
                        acc += w / total;
                        acc
                    })
                    .collect::<Vec<_>>();
                SizeDistribution::Sieve {
                    radii: radii.clone(),
                    cumulative,
                }
            }
        })
    }
}

impl SizeDistribution {
    /// Smallest and largest radius it can draw [m].
    pub fn bounds(&self) -> (f64, f64) {
        match self {
            SizeDistribution::Mono(r) => (*r, *r),
            SizeDistribution::Uniform { min, max }
            | SizeDistribution::Normal { min, max, .. }
            | SizeDistribution::LogNormal { min, max, .. } => (*min, *max),
            SizeDistribution::Sieve { radii, .. } => (
                radii.iter().copied().fold(f64::INFINITY, f64::min),
                radii.iter().copied().fold(0.0, f64::max),
            ),
        }
    }

    /// Draws one radius [m].
    pub fn sample(&self, rng: &mut rand_chacha::ChaCha8Rng) -> f64 {
        match self {
            SizeDistribution::Mono(r) => *r,
            SizeDistribution::Uniform { min, max } => rng.random_range(*min..=*max),
            SizeDistribution::Normal {
                mean,
                std,
                min,
                max,
            } => match rand_distr::Normal::new(*mean, *std) {
                Ok(d) => redraw(|| d.sample(rng), *min, *max),
                Err(_) => *mean,
            },
            SizeDistribution::LogNormal {
                median,
                sigma,
                min,
                max,
            } => match rand_distr::LogNormal::new(median.ln(), *sigma) {
                Ok(d) => redraw(|| d.sample(rng), *min, *max),
                Err(_) => *median,
            },
            SizeDistribution::Sieve { radii, cumulative } => {
                let u: f64 = rng.random();
                let i = cumulative.partition_point(|&c| c < u).min(radii.len() - 1);
                radii[i]
            }
        }
    }
}

/// Draws until the value falls in [lo, hi] (truncation); after 1000 misses, the nearer bound.
fn redraw(mut draw: impl FnMut() -> f64, lo: f64, hi: f64) -> f64 {
    let mut x = draw();
    for _ in 0..1000 {
        if x >= lo && x <= hi {
            return x;
        }
        x = draw();
    }
    x.clamp(lo, hi)
}
