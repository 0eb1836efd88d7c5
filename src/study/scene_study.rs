//! Accuracy studies on a user's scene (placeholder until it lands).
