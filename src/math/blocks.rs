//! Fixed row blocks for the threaded stages.
//!
//! A threaded stage cuts its rows into contiguous blocks that depend only on the number of
//! rows and the thread count, runs one block per worker (rayon's pool), and combines the
//! blocks' results in block order. So a run is bit-identical for a given thread count, and a
//! stage whose rows are independent (no sum across rows) gives the serial result exactly.

use std::ops::Range;

/// Boundaries of `blocks` contiguous blocks of equal row counts over `0..n`: block `t` is
/// `b[t]..b[t + 1]`, `b[0] = 0`, `b[blocks] = n`.
pub fn block_bounds(n: usize, blocks: usize) -> Vec<usize> {
    let blocks = blocks.max(1);
    (0..=blocks).map(|t| n * t / blocks).collect()
}

/// Most threads (blocks) a run may use: each block owns its scratch, so the count bounds the
/// memory a stage takes.
pub const MAX_THREADS: usize = 1024;

/// Checks a requested thread count: 0 or more than [`MAX_THREADS`] is an error (the reason);
/// more than 4 × the cores of this machine runs (a run is bit-identical for a given count, so
/// a count from another machine is honoured) but comes with a warning, since the extra blocks
/// only add overhead here.
pub fn check_threads(threads: usize) -> Result<Option<String>, String> {
    if threads == 0 {
        return Err("must be ≥ 1 (got 0)".into());
    }
    if threads > MAX_THREADS {
        return Err(format!("must be at most {MAX_THREADS} (got {threads})"));
    }
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    Ok((threads > 4 * cores).then(|| {
        format!(
            "{threads} threads on a machine with {cores} cores: the blocks beyond the cores add only overhead (the results are those of {threads} threads, bit for bit)"
        )
    }))
}

/// Fewest rows for which a light per-row pass (an integrator kick, a few ns a row) runs in
/// blocks on several threads; below it the pass takes less time than waking the pool
/// (~10 µs).
pub const PARALLEL_ROWS: usize = 4096;

/// Fewest rows for which a heavy per-row pass (a wall contact or a wall query, ~0.1 µs a row)
/// runs in blocks on several threads.
pub const PARALLEL_CONTACTS: usize = 256;

/// Fewest listed pairs for which the contact pair pass (~50 ns a pair) runs in blocks on
/// several threads: below it, a 2-thread run of a small scene was slower than a serial one.
pub const PARALLEL_PAIRS: usize = 2048;

/// [`block_bounds`] of a pass over `n` rows on `threads` threads: one block below `min_rows`
/// rows ([`PARALLEL_ROWS`], [`PARALLEL_CONTACTS`]).
pub fn row_blocks(n: usize, threads: usize, min_rows: usize) -> Vec<usize> {
    block_bounds(n, if n >= min_rows { threads.max(1) } else { 1 })
}

/// Moves each inner boundary of `bounds` (positions into `n` rows) forward until `joined(b)`
/// is false, `joined(b)` telling whether row `b` continues the run of row `b − 1` (one
/// particle's entries), so that no run is cut between two blocks.
pub fn align_blocks(bounds: &mut [usize], n: usize, joined: impl Fn(usize) -> bool) {
    let last = bounds.len().saturating_sub(1);
    for t in 1..last {
        let mut b = bounds[t].max(bounds[t - 1]);
        while b > 0 && b < n && joined(b) {
            b += 1;
        }
        bounds[t] = b.min(n);
    }
}

/// Runs `f(rows, item)` for every block of `bounds` ([`block_bounds`]) with its own item of
/// `items` (one per block), in parallel when there is more than one block.
pub fn for_blocks<T: Send>(
    bounds: &[usize],
    items: &mut [T],
    f: impl Fn(Range<usize>, &mut T) + Sync,
) {
    let blocks = bounds.len().saturating_sub(1).min(items.len());
    if blocks == 1 {
        f(bounds[0]..bounds[1], &mut items[0]);
        return;
    }
    let f = &f;
    rayon::scope(|s| {
        for (t, item) in items.iter_mut().enumerate().take(blocks) {
            let rows = bounds[t]..bounds[t + 1];
            s.spawn(move |_| f(rows, item));
        }
    });
}

/// Splits `data` at the block boundaries `bounds` (positions into `data`, non-decreasing,
/// last = `data.len()`) into one mutable chunk per block.
pub fn split_blocks<'a, T>(mut data: &'a mut [T], bounds: &[usize]) -> Vec<&'a mut [T]> {
    let mut out = Vec::with_capacity(bounds.len().saturating_sub(1));
    for w in bounds.windows(2) {
        let (head, tail) = data.split_at_mut(w[1] - w[0]);
        out.push(head);
        data = tail;
    }
    out
}

/// Fills `out` with `f(k)` for every index `k`, in `blocks` parallel blocks (the values do not
/// depend on the blocks).
pub fn fill_blocks<T: Send>(out: &mut [T], blocks: usize, f: impl Fn(usize) -> T + Sync) {
    let bounds = block_bounds(out.len(), blocks);
    let mut chunks = split_blocks(out, &bounds);
    for_blocks(&bounds, &mut chunks, |rows, chunk| {
        for (slot, k) in chunk.iter_mut().zip(rows) {
            *slot = f(k);
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocks_cover_the_rows_once_in_order() {
        for (n, t) in [(0, 1), (1, 4), (10, 3), (1000, 2), (7, 7)] {
            let b = block_bounds(n, t);
            assert_eq!((b[0], b[t], b.len()), (0, n, t + 1));
            assert!(b.windows(2).all(|w| w[0] <= w[1]));
        }
    }

    #[test]
    fn aligned_blocks_never_cut_a_run_of_equal_keys() {
        let keys = [0, 0, 1, 1, 1, 2, 3, 3, 3, 3, 4];
        let mut b = block_bounds(keys.len(), 4);
        align_blocks(&mut b, keys.len(), |k| keys[k] == keys[k - 1]);
        assert_eq!((b[0], b[4]), (0, keys.len()));
        assert!(b.windows(2).all(|w| w[0] <= w[1]));
        for &x in &b[1..4] {
            assert!(x == keys.len() || keys[x] != keys[x - 1], "{b:?}");
        }
    }

    #[test]
    fn filled_blocks_equal_the_serial_fill() {
        let mut a = vec![0u64; 1001];
        fill_blocks(&mut a, 3, |k| (k as u64).pow(2) ^ 0x5a5a);
        let want: Vec<u64> = (0..1001u64).map(|k| k.pow(2) ^ 0x5a5a).collect();
        assert_eq!(a, want);
    }
}
