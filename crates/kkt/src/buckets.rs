//! Nodes kept in buckets by an integer key (a degree), with the smallest key found in
//! amortised constant time: the priority queue of minimum-degree pivoting.

const NONE: usize = usize::MAX;

/// A node's neighbours in its bucket's list and its key (NONE when it is in no bucket), kept
/// together: minimum degree moves every neighbour of every pivot between buckets.
#[derive(Debug, Clone, Copy)]
struct Link {
    next: usize,
    prev: usize,
    key: usize,
}

/// Doubly linked lists of nodes, one per key in `0..=max_key`.
#[derive(Debug, Clone)]
pub(crate) struct Buckets {
    head: Vec<usize>,
    links: Vec<Link>,
    /// No non-empty bucket below this key.
    lowest: usize,
}

impl Buckets {
    pub(crate) fn new(nodes: usize, max_key: usize) -> Self {
        Self {
            head: vec![NONE; max_key + 1],
            links: vec![
                Link {
                    next: NONE,
                    prev: NONE,
                    key: NONE,
                };
                nodes
            ],
            lowest: max_key + 1,
        }
    }

    /// Empties every bucket.
    pub(crate) fn clear(&mut self) {
        self.head.fill(NONE);
        for link in &mut self.links {
            link.key = NONE;
        }
        self.lowest = self.head.len();
    }

    /// Puts `node` (not in any bucket) into bucket `key` (clamped to the largest).
    pub(crate) fn insert(&mut self, node: usize, key: usize) {
        let key = key.min(self.head.len() - 1);
        let first = self.head[key];
        self.links[node] = Link {
            next: first,
            prev: NONE,
            key,
        };
        if first != NONE {
            self.links[first].prev = node;
        }
        self.head[key] = node;
        self.lowest = self.lowest.min(key);
    }

    /// Takes `node` out of its bucket, if it is in one.
    pub(crate) fn remove(&mut self, node: usize) {
        let Link { next, prev, key } = self.links[node];
        if key == NONE {
            return;
        }
        if prev == NONE {
            self.head[key] = next;
        } else {
            self.links[prev].next = next;
        }
        if next != NONE {
            self.links[next].prev = prev;
        }
        self.links[node].key = NONE;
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
