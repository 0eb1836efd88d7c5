//! Where integrators fail (placeholder until the stability study lands).
