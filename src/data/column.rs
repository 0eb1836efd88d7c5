//! Optional particle columns: per-particle quantities that only some scenes use.

use serde::{Deserialize, Serialize};

/// A per-particle column that a scene turns on only when it uses the quantity (the side bits of
/// measurement planes, clump membership, surface liquid): off, it stores nothing and the loops
/// that would read it are skipped, so a scene pays nothing for a feature it does not turn on.
/// On, it holds one value per particle, kept in step by [`super::ParticleSet`]'s push, permute
/// and retain.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct OptionalColumn<T>(Option<Vec<T>>);

impl<T> Default for OptionalColumn<T> {
    fn default() -> Self {
        Self(None)
    }
}

impl<T: Copy> OptionalColumn<T> {
    /// A column that is off.
    pub fn off() -> Self {
        Self(None)
    }

    /// A column that is on, with these values (one per particle).
    pub fn on(values: Vec<T>) -> Self {
        Self(Some(values))
    }

    /// Whether the column is on.
    #[inline]
    pub fn is_on(&self) -> bool {
        self.0.is_some()
    }

    /// The values, `None` when the column is off.
    #[inline]
    pub fn values(&self) -> Option<&[T]> {
        self.0.as_deref()
    }

    /// The values for writing, `None` when the column is off.
    #[inline]
    pub fn values_mut(&mut self) -> Option<&mut [T]> {
        self.0.as_deref_mut()
    }

    /// The value of particle `i`, `None` when the column is off (or `i` is out of range).
    #[inline]
    pub fn get(&self, i: usize) -> Option<T> {
        self.0.as_ref().and_then(|v| v.get(i).copied())
    }

    /// Number of values (0 when off).
    pub fn len(&self) -> usize {
        self.0.as_ref().map_or(0, Vec::len)
    }

    /// True when the column holds no value (off, or on for no particle).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Appends `value` when the column is on (a new particle); nothing when off.
    pub fn push(&mut self, value: T) {
        if let Some(v) = &mut self.0 {
            v.push(value);
        }
    }

    /// Makes room for `additional` more values when on (nothing when off).
    pub fn reserve_exact(&mut self, additional: usize) {
        if let Some(v) = &mut self.0 {
            v.reserve_exact(additional);
        }
    }

    /// Reorders the values by `order` (new slot `k` takes old slot `order[k]`) when on.
    pub fn permute(&mut self, order: &[u32]) {
        if let Some(v) = &mut self.0 {
            let old = std::mem::take(v);
            v.extend(order.iter().map(|&o| old[o as usize]));
        }
    }

    /// Keeps the values whose `keep` entry is true, in their order, when on.
    pub fn retain(&mut self, keep: &[bool]) {
        if let Some(v) = &mut self.0 {
            let mut k = keep.iter();
            v.retain(|_| k.next().copied().unwrap_or(true));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_off_column_stores_nothing_and_ignores_pushes() {
        let mut c = OptionalColumn::<f64>::off();
        c.push(1.0);
        c.permute(&[]);
        assert!(!c.is_on());
        assert_eq!((c.len(), c.get(0), c.values()), (0, None, None));
    }

    #[test]
    fn an_on_column_follows_push_permute_and_retain() {
        let mut c = OptionalColumn::on(vec![1u32, 2]);
        c.push(3);
        c.permute(&[2, 0, 1]);
        assert_eq!(c.values(), Some(&[3, 1, 2][..]));
        c.retain(&[true, false, true]);
        assert_eq!(c.values(), Some(&[3, 2][..]));
        assert_eq!(c.get(1), Some(2));
    }
}
