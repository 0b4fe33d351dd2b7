//! Square bit matrices: the adjacency of the elimination graph, one bit row per node.

/// An `n x n` bit matrix stored row by row in 64-bit words.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub(crate) struct BitMatrix {
    words_per_row: usize,
    words: Vec<u64>,
}

impl BitMatrix {
    pub(crate) fn new(n: usize) -> Self {
        let words_per_row = n.div_ceil(64);
        Self {
            words_per_row,
            words: vec![0; words_per_row * n],
        }
    }

    pub(crate) fn set(&mut self, row: usize, col: usize) {
        self.words[row * self.words_per_row + col / 64] |= 1 << (col % 64);
    }

    pub(crate) fn clear(&mut self, row: usize, col: usize) {
        self.words[row * self.words_per_row + col / 64] &= !(1 << (col % 64));
    }

    pub(crate) fn row(&self, row: usize) -> &[u64] {
        &self.words[row * self.words_per_row..(row + 1) * self.words_per_row]
    }

    /// `row |= bits`.
    pub(crate) fn or_row(&mut self, row: usize, bits: &[u64]) {
        let start = row * self.words_per_row;
        for (w, b) in self.words[start..start + self.words_per_row]
            .iter_mut()
            .zip(bits)
        {
            *w |= b;
        }
    }

    pub(crate) fn count_row(&self, row: usize) -> usize {
        count_ones(self.row(row))
    }

    /// Set bits in the union of rows `a` and `b`.
    pub(crate) fn count_union(&self, a: usize, b: usize) -> usize {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("popcnt") {
            // SAFETY: the processor has the popcnt instruction.
            return unsafe { count_union_popcnt(self.row(a), self.row(b)) };
        }
        count_union_portable(self.row(a), self.row(b))
    }

    /// Copies `other` (same size) into `self` without reallocating.
    pub(crate) fn copy_from(&mut self, other: &BitMatrix) {
        self.words_per_row = other.words_per_row;
        self.words.clear();
        self.words.extend_from_slice(&other.words);
    }
}

/// Set bits in `words`, with the popcnt instruction where the processor has it: the default
/// x86-64 target lacks it, and its portable replacement made the degree updates of minimum
/// degree several times dearer.
pub(crate) fn count_ones(words: &[u64]) -> usize {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("popcnt") {
        // SAFETY: the processor has the popcnt instruction.
        return unsafe { count_ones_popcnt(words) };
    }
    count_ones_portable(words)
}

#[inline(always)]
fn count_ones_portable(words: &[u64]) -> usize {
    words.iter().map(|w| w.count_ones() as usize).sum()
}

#[inline(always)]
fn count_union_portable(a: &[u64], b: &[u64]) -> usize {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x | y).count_ones() as usize)
        .sum()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "popcnt")]
fn count_ones_popcnt(words: &[u64]) -> usize {
    count_ones_portable(words)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "popcnt")]
fn count_union_popcnt(a: &[u64], b: &[u64]) -> usize {
    count_union_portable(a, b)
}

/// Appends the indices of the set bits of `bits` to `out`, in increasing order.
pub(crate) fn push_ones(bits: &[u64], out: &mut Vec<usize>) {
    for (k, &word) in bits.iter().enumerate() {
        let mut w = word;
        while w != 0 {
            out.push(k * 64 + w.trailing_zeros() as usize);
            w &= w - 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_set_clear_merge_and_list_their_bits() {
        let mut m = BitMatrix::new(130);
        m.set(3, 0);
        m.set(3, 64);
        m.set(3, 129);
        m.set(5, 7);
        m.clear(3, 64);
        let other = m.row(5).to_vec();
        m.or_row(3, &other);
        let mut ones = Vec::new();
        push_ones(m.row(3), &mut ones);
        assert_eq!(ones, vec![0, 7, 129]);
        assert_eq!(m.count_row(3), 3);
        assert_eq!(m.count_union(3, 5), 3);
        m.set(5, 1);
        assert_eq!(m.count_union(3, 5), 4);
        assert_eq!(count_ones(m.row(5)), 2);
        assert_eq!(m.count_row(4), 0);
    }
}
