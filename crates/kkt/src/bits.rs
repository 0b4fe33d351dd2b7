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
        self.row(row).iter().map(|w| w.count_ones() as usize).sum()
    }

    /// Copies `other` (same size) into `self` without reallocating.
    pub(crate) fn copy_from(&mut self, other: &BitMatrix) {
        self.words_per_row = other.words_per_row;
        self.words.clear();
        self.words.extend_from_slice(&other.words);
    }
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
        assert_eq!(m.count_row(4), 0);
    }
}
