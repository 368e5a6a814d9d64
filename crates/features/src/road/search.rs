//! Galloping search: the partition point of a sorted slice found from a nearby guess in
//! O(log distance) steps, so that projections near their hint do not binary-search the whole
//! reference line (an hour's line has ~36,000 vertices; the top levels of a full search miss
//! the cache).

/// The index of the first element of `v` for which `pred` is false, `v` partitioned (all
/// `true` before all `false`), as [`slice::partition_point`] — searched outwards from `guess`.
#[inline]
pub fn partition_from(v: &[f64], guess: usize, pred: impl Fn(f64) -> bool) -> usize {
    let n = v.len();
    if n == 0 {
        return 0;
    }
    let g = guess.min(n - 1);
    // [lo, hi) holds the partition point: pred(v[lo - 1]) and !pred(v[hi]) where they exist.
    let (lo, hi) = if pred(v[g]) {
        let (mut lo, mut step) = (g + 1, 1usize);
        loop {
            let probe = g + step;
            if probe >= n {
                break (lo, n);
            }
            if !pred(v[probe]) {
                break (lo, probe);
            }
            lo = probe + 1;
            step *= 2;
        }
    } else {
        let (mut hi, mut step) = (g, 1usize);
        loop {
            if step > g {
                break (0, hi);
            }
            let probe = g - step;
            if pred(v[probe]) {
                break (probe + 1, hi);
            }
            hi = probe;
            step *= 2;
        }
    };
    lo + v[lo..hi].partition_point(|&x| pred(x))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn agrees_with_partition_point(
            mut v in proptest::collection::vec(-100.0f64..100.0, 0..200),
            guess in 0usize..250,
            target in -120.0f64..120.0,
        ) {
            v.sort_by(f64::total_cmp);
            let want = v.partition_point(|&x| x <= target);
            prop_assert_eq!(partition_from(&v, guess, |x| x <= target), want);
            let want = v.partition_point(|&x| x < target);
            prop_assert_eq!(partition_from(&v, guess, |x| x < target), want);
        }
    }

    #[test]
    fn repeated_values_and_ends() {
        let v = [0.0, 0.0, 0.0, 1.0, 2.0, 2.0, 2.0];
        for g in 0..10 {
            assert_eq!(partition_from(&v, g, |x| x < 0.0), 0);
            assert_eq!(partition_from(&v, g, |x| x <= 0.0), 3);
            assert_eq!(partition_from(&v, g, |x| x < 2.0), 4);
            assert_eq!(partition_from(&v, g, |x| x <= 2.0), 7);
        }
    }
}
