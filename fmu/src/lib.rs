//! FMI co-simulation export of Demeter scenes (the C entry points come with the FMU issue).
//!
//! This crate starts with the time-base rule every `doStep` uses: a communication step `H` is
//! split into `n` DEM substeps of the scene's `h`, with a round-off tolerance, and a step that
//! does not divide is refused rather than silently changing the time base.
#![warn(missing_docs)]
// units are written in brackets (`[m/s]`), not intra-doc links
#![allow(rustdoc::broken_intra_doc_links)]

/// Relative tolerance on `H / h` being an integer: 1e-9, far above the round-off of an
/// importer's `t + H` arithmetic (≈1e-16 relative per operation) and far below one substep.
pub const SUBSTEP_TOLERANCE: f64 = 1e-9;

/// Why a communication step cannot be split into substeps.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SubstepError {
    /// H or h is not a positive finite number
    #[error("communication step {big} s and substep {small} s must be positive and finite")]
    NotPositive {
        /// communication step [s]
        big: f64,
        /// DEM substep [s]
        small: f64,
    },
    /// H is not an integer multiple of h within the tolerance
    #[error(
        "communication step {big} s is not a multiple of the DEM step {small} s (H/h = {ratio}); use a multiple of the DEM step"
    )]
    NotAMultiple {
        /// communication step [s]
        big: f64,
        /// DEM substep [s]
        small: f64,
        /// H / h
        ratio: f64,
    },
}

/// Number of DEM substeps of size `h` [s] in a communication step `big` [s].
///
/// Rule: `n = round(H/h)` if `|H/h − n| ≤ SUBSTEP_TOLERANCE · max(1, H/h)` and `n ≥ 1`;
/// otherwise the step is refused. `ceil(H/h)` without a tolerance would double-count a substep
/// whenever the importer's H carries round-off.
pub fn substeps(big: f64, h: f64) -> Result<u64, SubstepError> {
    if !(big.is_finite() && h.is_finite() && big > 0.0 && h > 0.0) {
        return Err(SubstepError::NotPositive { big, small: h });
    }
    let ratio = big / h;
    let n = ratio.round();
    if n >= 1.0 && (ratio - n).abs() <= SUBSTEP_TOLERANCE * ratio.max(1.0) {
        Ok(n as u64)
    } else {
        Err(SubstepError::NotAMultiple {
            big,
            small: h,
            ratio,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn communication_step_with_round_off_gives_the_intended_substeps() {
        let h = 1.7308e-5;
        let big = 100.0 * h * (1.0 + 3e-16);
        assert_eq!(substeps(big, h), Ok(100));
        // an importer's t_{k+1} − t_k
        let (t0, t1) = (0.1_f64, 0.1 + 0.01);
        assert_eq!(substeps(t1 - t0, 1e-4), Ok(100));
    }

    #[test]
    fn communication_step_that_does_not_divide_is_refused() {
        assert!(matches!(
            substeps(1.5e-4, 1e-4),
            Err(SubstepError::NotAMultiple { .. })
        ));
        assert!(matches!(
            substeps(0.5e-4, 1e-4),
            Err(SubstepError::NotAMultiple { .. })
        ));
        assert!(matches!(
            substeps(-1.0, 1e-4),
            Err(SubstepError::NotPositive { .. })
        ));
    }
}
