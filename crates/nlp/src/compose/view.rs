//! The views a term sees: its variable sets' values and its blocks' value slots.

use std::ops::Range;

/// The current values of the variable sets a term reads, in the order the term listed them.
#[derive(Debug, Clone, Copy)]
pub struct VarSlices<'a> {
    x: &'a [f64],
    ranges: &'a [Range<usize>],
}

impl<'a> VarSlices<'a> {
    /// A view of `x` through the global index ranges of a term's variable sets.
    pub fn new(x: &'a [f64], ranges: &'a [Range<usize>]) -> Self {
        Self { x, ranges }
    }

    /// Values of the term's `k`-th variable set.
    pub fn set(&self, k: usize) -> &'a [f64] {
        &self.x[self.ranges[k].clone()]
    }

    /// Number of variable sets the term reads.
    pub fn len(&self) -> usize {
        self.ranges.len()
    }

    /// True if the term reads no variable set.
    pub fn is_empty(&self) -> bool {
        self.ranges.is_empty()
    }
}

/// Value slots of a term's blocks, one slice per block in the order the term declared them.
///
/// Terms assign every slot of every block on each call (the composite does not clear them);
/// merging with other terms happens in the composite.
#[derive(Debug)]
pub struct BlockValues<'a> {
    values: &'a mut [f64],
    ranges: &'a [Range<usize>],
}

impl<'a> BlockValues<'a> {
    /// Slots `ranges[k]` of `values` form block `k`.
    pub fn new(values: &'a mut [f64], ranges: &'a [Range<usize>]) -> Self {
        Self { values, ranges }
    }

    /// The value slots of block `k`, in the order of that block's pattern.
    pub fn block(&mut self, k: usize) -> &mut [f64] {
        &mut self.values[self.ranges[k].clone()]
    }

    /// All value slots and the blocks' ranges in them, for a term that indexes its blocks
    /// itself.
    pub(crate) fn parts(&mut self) -> (&mut [f64], &[Range<usize>]) {
        (self.values, self.ranges)
    }

    /// Number of blocks.
    pub fn len(&self) -> usize {
        self.ranges.len()
    }

    /// True if there are no blocks.
    pub fn is_empty(&self) -> bool {
        self.ranges.is_empty()
    }
}
