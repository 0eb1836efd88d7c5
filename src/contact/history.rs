//! Contact history carried as one unit.
//!
//! Every part of a contact law declares the history it keeps per contact (the tangential
//! spring's displacement, the rolling spring's moment, the adhesive [`Bond`], the normal law's
//! plastic state); [`HistoryLayout`] is their union for a scene's law, and [`ContactHistory`]
//! holds one record per candidate contact as columns (only the columns the layout turns on
//! are stored). Rebuilds, compaction and the thread-block split of the force kernel act on
//! the history as a whole, so a new part with history needs no change there.

use super::{AdhesionLaw, Bond, Law, NormalLaw, RollingLaw, TangentialLaw};
use crate::math::{Linear, Space, fill_blocks};
use serde::{Deserialize, Serialize};

/// Which history columns a contact law keeps.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct HistoryLayout {
    /// shear displacement ξ [m] (kept for every law, frictionless included, so that switching
    /// friction on in a checkpointed scene is harmless)
    pub shear: bool,
    /// rolling-spring moment [N·m]
    pub rolling: bool,
    /// adhesive bond (liquid bridge, largest overlap)
    pub bond: bool,
    /// normal-law history (the largest overlap of a plastic law) [m]
    pub normal: bool,
}

impl HistoryLayout {
    /// The layout a composed law declares.
    pub fn of<N: NormalLaw, T: TangentialLaw, R: RollingLaw, A: AdhesionLaw>(
        _: &Law<N, T, R, A>,
    ) -> Self {
        Self {
            shear: true,
            rolling: R::HISTORY,
            bond: A::ACTIVE,
            normal: N::HISTORY,
        }
    }
}

/// Where an entry of a carried history comes from ([`ContactHistory::carried`]): an old entry,
/// stored the same way round or flipped, or none (a new contact). Packed into 8 bytes (the
/// old entry times two, plus one when flipped; `u64::MAX` for none), half of an
/// `Option<(usize, bool)>`: a rebuild holds one per candidate pair while both the old and the
/// new history are alive, the peak of its memory.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Carry(u64);

impl Carry {
    /// A new contact: no old entry.
    pub const NEW: Carry = Carry(u64::MAX);

    /// Old entry `old`, negated when `flip`.
    #[inline]
    pub fn from(old: usize, flip: bool) -> Carry {
        Carry(((old as u64) << 1) | u64::from(flip))
    }

    /// The old entry and whether it flips, `None` for a new contact.
    #[inline]
    pub fn get(self) -> Option<(usize, bool)> {
        (self != Carry::NEW).then_some(((self.0 >> 1) as usize, self.0 & 1 == 1))
    }
}

/// The history of a list of contacts: one record per entry, as columns.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct ContactHistory<S: Space> {
    layout: HistoryLayout,
    /// shear spring displacement of each entry [m] (zero when not touching)
    pub shear: Vec<S::V>,
    /// rolling-spring moment of each entry [N·m] (empty unless the layout keeps it)
    pub rolling: Vec<S::A>,
    /// adhesive state of each entry (empty unless the layout keeps it)
    pub bond: Vec<Bond>,
    /// normal-law history of each entry [m] (empty unless the layout keeps it)
    pub normal: Vec<f64>,
}

/// Mutable access to one contact's history; parts a law does not keep point at scratch.
pub struct HistoryMut<'a, S: Space> {
    /// shear displacement [m]
    pub shear: &'a mut S::V,
    /// rolling moment [N·m]
    pub rolling: &'a mut S::A,
    /// adhesive bond
    pub bond: &'a mut Bond,
    /// normal-law history [m]
    pub normal: &'a mut f64,
}

/// A contiguous block of entries of a [`ContactHistory`], borrowed mutably (one per thread).
pub struct HistoryBlock<'a, S: Space> {
    /// first entry of the block in the whole history
    pub start: usize,
    pub(crate) shear: &'a mut [S::V],
    pub(crate) rolling: &'a mut [S::A],
    pub(crate) bond: &'a mut [Bond],
    pub(crate) normal: &'a mut [f64],
}

/// Scratch records for the parts a law does not keep.
pub struct Spare<S: Space> {
    pub(crate) rolling: S::A,
    pub(crate) bond: Bond,
    pub(crate) normal: f64,
}

impl<S: Space> Default for Spare<S> {
    fn default() -> Self {
        Self {
            rolling: S::A::zero(),
            bond: Bond::default(),
            normal: 0.0,
        }
    }
}

/// `out[k]` = entry `source[k]` of `from`, negated when the pair is now stored the other way
/// round (a shear displacement or a rolling moment is body a's relative to b); zero for a new
/// contact.
fn carry_signed<T: Linear>(out: &mut [T], from: &[T], source: &[Carry], threads: usize) {
    fill_blocks(out, threads, |k| match source[k].get() {
        Some((k, flip)) => {
            let h = from[k];
            if flip { -h } else { h }
        }
        None => T::zero(),
    });
}

impl<S: Space> Default for ContactHistory<S> {
    fn default() -> Self {
        Self::new(HistoryLayout {
            shear: true,
            ..HistoryLayout::default()
        })
    }
}

impl<S: Space> ContactHistory<S> {
    /// An empty history of the given layout.
    pub fn new(layout: HistoryLayout) -> Self {
        Self {
            layout,
            shear: Vec::new(),
            rolling: Vec::new(),
            bond: Vec::new(),
            normal: Vec::new(),
        }
    }

    /// The layout.
    pub fn layout(&self) -> HistoryLayout {
        self.layout
    }

    /// Changes the layout, giving newly kept columns fresh records and dropping the others.
    pub fn set_layout(&mut self, layout: HistoryLayout) {
        self.layout = layout;
        self.resize(self.len());
    }

    /// Number of entries.
    pub fn len(&self) -> usize {
        self.shear.len()
    }

    /// True without entries.
    pub fn is_empty(&self) -> bool {
        self.shear.is_empty()
    }

    /// Bytes reserved by the columns.
    pub fn allocated_bytes(&self) -> usize {
        self.shear.capacity() * std::mem::size_of::<S::V>()
            + self.rolling.capacity() * std::mem::size_of::<S::A>()
            + self.bond.capacity() * std::mem::size_of::<Bond>()
            + self.normal.capacity() * std::mem::size_of::<f64>()
    }

    /// Resizes every kept column to `n` entries (new entries fresh).
    pub fn resize(&mut self, n: usize) {
        let l = self.layout;
        self.shear.resize(n, S::V::zero());
        self.rolling
            .resize(if l.rolling { n } else { 0 }, S::A::zero());
        self.bond
            .resize(if l.bond { n } else { 0 }, Bond::default());
        self.normal.resize(if l.normal { n } else { 0 }, 0.0);
    }

    /// Checks that every kept column has `n` entries and the others none.
    pub fn validate(&self, n: usize) -> Result<(), String> {
        let l = self.layout;
        let want = |on: bool| if on { n } else { 0 };
        if self.shear.len() != n
            || self.rolling.len() != want(l.rolling)
            || self.bond.len() != want(l.bond)
            || self.normal.len() != want(l.normal)
        {
            return Err(format!(
                "contact history columns ({}, {}, {}, {}) do not match {n} entries",
                self.shear.len(),
                self.rolling.len(),
                self.bond.len(),
                self.normal.len()
            ));
        }
        Ok(())
    }

    /// Forgets entry `k`'s history (the contact ended).
    #[inline]
    pub fn forget(&mut self, k: usize) {
        self.shear[k] = S::V::zero();
        if self.layout.rolling {
            self.rolling[k] = S::A::zero();
        }
        if self.layout.bond {
            self.bond[k] = Bond::default();
        }
        if self.layout.normal {
            self.normal[k] = 0.0;
        }
    }

    /// Moves entry `from`'s history to entry `to` and forgets `from` (a contact handed from
    /// one wall primitive to its neighbour).
    pub fn hand_over(&mut self, from: usize, to: usize) {
        self.shear[to] = self.shear[from];
        if self.layout.rolling {
            self.rolling[to] = self.rolling[from];
        }
        if self.layout.bond {
            self.bond[to] = self.bond[from];
        }
        if self.layout.normal {
            self.normal[to] = self.normal[from];
        }
        self.forget(from);
    }

    /// A new history whose entry `k` is entry `source[k]` of this one: [`Carry::from`]`(old,
    /// flip)` carries entry `old`, with the vector parts negated when `flip` (the pair is now
    /// stored the other way round: a shear displacement or a rolling moment is body a's
    /// relative to b); [`Carry::NEW`] is a new contact.
    pub fn carried(&self, source: &[Carry], threads: usize) -> Self {
        let mut out = Self::new(self.layout);
        out.resize(source.len());
        self.carry_into(source, &mut out, 0, threads);
        out
    }

    /// Writes entries `at .. at + source.len()` of `out` (a history of this layout) as
    /// [`ContactHistory::carried`] would: a rebuild carries its list in runs of rows, so that
    /// only one run's sources are alive at a time beside the two histories.
    pub fn carry_into(&self, source: &[Carry], out: &mut Self, at: usize, threads: usize) {
        let l = self.layout;
        let r = at..at + source.len();
        // each entry is copied alone, so every thread count gives the same history
        carry_signed(&mut out.shear[r.clone()], &self.shear, source, threads);
        if l.rolling {
            carry_signed(&mut out.rolling[r.clone()], &self.rolling, source, threads);
        }
        if l.bond {
            fill_blocks(&mut out.bond[r.clone()], threads, |k| {
                source[k]
                    .get()
                    .map_or(Bond::default(), |(k, _)| self.bond[k])
            });
        }
        if l.normal {
            fill_blocks(&mut out.normal[r], threads, |k| {
                source[k].get().map_or(0.0, |(k, _)| self.normal[k])
            });
        }
    }

    /// Appends the entries of `other` (of the same layout) after this history's.
    pub fn append(&mut self, other: &Self) {
        let l = self.layout;
        self.shear.extend_from_slice(&other.shear);
        if l.rolling {
            self.rolling.extend_from_slice(&other.rolling);
        }
        if l.bond {
            self.bond.extend_from_slice(&other.bond);
        }
        if l.normal {
            self.normal.extend_from_slice(&other.normal);
        }
    }

    /// A new history of the entries `keep` (in that order), for compaction.
    pub fn select(&self, keep: &[usize]) -> Self {
        let source: Vec<Carry> = keep.iter().map(|&k| Carry::from(k, false)).collect();
        self.carried(&source, 1)
    }

    /// Mutable access to entry `k`, with `spare` standing in for the columns not kept.
    #[inline(always)]
    pub fn entry<'a>(&'a mut self, k: usize, spare: &'a mut Spare<S>) -> HistoryMut<'a, S> {
        let l = self.layout;
        HistoryMut {
            shear: &mut self.shear[k],
            rolling: if l.rolling {
                &mut self.rolling[k]
            } else {
                &mut spare.rolling
            },
            bond: if l.bond {
                &mut self.bond[k]
            } else {
                &mut spare.bond
            },
            normal: if l.normal {
                &mut self.normal[k]
            } else {
                &mut spare.normal
            },
        }
    }

    /// The whole history as one block.
    pub fn block(&mut self) -> HistoryBlock<'_, S> {
        HistoryBlock {
            start: 0,
            shear: &mut self.shear,
            rolling: &mut self.rolling,
            bond: &mut self.bond,
            normal: &mut self.normal,
        }
    }

    /// Splits the history into consecutive blocks of `lens` entries (which sum to at most the
    /// length), for the threads of the force kernel.
    pub fn blocks(&mut self, lens: &[usize]) -> Vec<HistoryBlock<'_, S>> {
        let l = self.layout;
        let mut out = Vec::with_capacity(lens.len());
        let mut shear: &mut [S::V] = &mut self.shear;
        let mut rolling: &mut [S::A] = &mut self.rolling;
        let mut bond: &mut [Bond] = &mut self.bond;
        let mut normal: &mut [f64] = &mut self.normal;
        let mut start = 0;
        for &n in lens {
            let (a, b) = std::mem::take(&mut shear).split_at_mut(n);
            shear = b;
            let (c, d) = std::mem::take(&mut rolling).split_at_mut(if l.rolling { n } else { 0 });
            rolling = d;
            let (e, f) = std::mem::take(&mut bond).split_at_mut(if l.bond { n } else { 0 });
            bond = f;
            let (g, h) = std::mem::take(&mut normal).split_at_mut(if l.normal { n } else { 0 });
            normal = h;
            out.push(HistoryBlock {
                start,
                shear: a,
                rolling: c,
                bond: e,
                normal: g,
            });
            start += n;
        }
        out
    }
}

impl<S: Space> HistoryBlock<'_, S> {
    /// Mutable access to the whole history's entry `k` (which lies in this block) for the law
    /// `law`: the columns it keeps, decided at compile time, and `spare` for the others.
    #[inline(always)]
    pub fn entry<'b, N: NormalLaw, T: TangentialLaw, R: RollingLaw, A: AdhesionLaw>(
        &'b mut self,
        _law: &Law<N, T, R, A>,
        k: usize,
        spare: &'b mut Spare<S>,
    ) -> HistoryMut<'b, S> {
        let i = k - self.start;
        HistoryMut {
            shear: &mut self.shear[i],
            rolling: if R::HISTORY {
                &mut self.rolling[i]
            } else {
                &mut spare.rolling
            },
            bond: if A::ACTIVE {
                &mut self.bond[i]
            } else {
                &mut spare.bond
            },
            normal: if N::HISTORY {
                &mut self.normal[i]
            } else {
                &mut spare.normal
            },
        }
    }
}
