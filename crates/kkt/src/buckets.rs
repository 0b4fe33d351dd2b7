//! Nodes kept in buckets by an integer key (a degree), with the smallest key found in
//! amortised constant time: the priority queue of minimum-degree pivoting.

const NONE: usize = usize::MAX;

/// Doubly linked lists of nodes, one per key in `0..=max_key`.
#[derive(Debug, Clone)]
pub(crate) struct Buckets {
    head: Vec<usize>,
    next: Vec<usize>,
    prev: Vec<usize>,
    /// The key of each node, or NONE if it is not in a bucket.
    key: Vec<usize>,
    /// No non-empty bucket below this key.
    lowest: usize,
}

impl Buckets {
    pub(crate) fn new(nodes: usize, max_key: usize) -> Self {
        Self {
            head: vec![NONE; max_key + 1],
            next: vec![NONE; nodes],
            prev: vec![NONE; nodes],
            key: vec![NONE; nodes],
            lowest: max_key + 1,
        }
    }

    /// Empties every bucket.
    pub(crate) fn clear(&mut self) {
        self.head.fill(NONE);
        self.key.fill(NONE);
        self.lowest = self.head.len();
    }

    /// Puts `node` (not in any bucket) into bucket `key` (clamped to the largest).
    pub(crate) fn insert(&mut self, node: usize, key: usize) {
        let key = key.min(self.head.len() - 1);
        let first = self.head[key];
        self.next[node] = first;
        self.prev[node] = NONE;
        if first != NONE {
            self.prev[first] = node;
        }
        self.head[key] = node;
        self.key[node] = key;
        self.lowest = self.lowest.min(key);
    }

    /// Takes `node` out of its bucket, if it is in one.
    pub(crate) fn remove(&mut self, node: usize) {
        let key = self.key[node];
        if key == NONE {
            return;
        }
        let (prev, next) = (self.prev[node], self.next[node]);
        if prev == NONE {
            self.head[key] = next;
        } else {
            self.next[prev] = next;
        }
        if next != NONE {
            self.prev[next] = prev;
        }
        self.key[node] = NONE;
    }

    /// A node of the smallest key and that key.
    pub(crate) fn lowest(&mut self) -> Option<(usize, usize)> {
        while self.lowest < self.head.len() {
            let node = self.head[self.lowest];
            if node != NONE {
                return Some((node, self.lowest));
            }
            self.lowest += 1;
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_lowest_key_is_found_after_inserts_and_removals() {
        let mut b = Buckets::new(5, 10);
        assert_eq!(b.lowest(), None);
        b.insert(0, 4);
        b.insert(1, 2);
        b.insert(2, 2);
        b.insert(3, 30);
        assert_eq!(b.lowest().map(|(_, k)| k), Some(2));
        b.remove(1);
        b.remove(2);
        b.remove(2);
        assert_eq!(b.lowest(), Some((0, 4)));
        b.remove(0);
        assert_eq!(b.lowest(), Some((3, 10)));
        b.insert(4, 1);
        assert_eq!(b.lowest(), Some((4, 1)));
        b.clear();
        assert_eq!(b.lowest(), None);
    }
}
