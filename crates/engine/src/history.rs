//! Contact history: the tangential spring `xi` of every contact, and the overlap each contact had when
//! the current protocol started, kept in the slots of the neighbour table (keyed by partner id).
//!
//! A scene allocates only what it needs: a law without a tangential spring has no spring buffer, and the
//! reference overlaps exist only after a protocol asked for them. When the neighbour list is rebuilt the
//! entries are carried to the new slots by matching partners (both rows are sorted by partner id).

use crate::neighbour::NeighbourList;
use crate::vec3::{Real, Vec3};

#[derive(Clone, Debug, Default)]
pub struct ContactHistory {
    /// Tangential spring per slot; empty when the law has no spring.
    pub springs: Vec<Vec3>,
    /// Overlap at the protocol's reference point per slot (`NaN`: not in contact then, or the contact
    /// has since ended); empty unless requested.
    pub reference_overlap: Vec<Real>,
}

impl ContactHistory {
    pub fn has_springs(&self) -> bool {
        !self.springs.is_empty()
    }

    pub fn has_reference(&self) -> bool {
        !self.reference_overlap.is_empty()
    }

    /// Allocate (zeroed) or drop the spring buffer for the given table.
    pub fn set_springs(&mut self, enabled: bool, slots: usize) {
        if enabled {
            if self.springs.len() != slots {
                self.springs = vec![Vec3::ZERO; slots];
            }
        } else {
            self.springs = Vec::new();
        }
    }

    /// Carry the entries from the table `old` to the table `new`, matching partners row by row.
    /// Pairs that are no longer listed are not in contact (the skin guarantees it), so nothing is lost.
    pub fn carry(&mut self, old: &NeighbourList, new: &NeighbourList) {
        if self.has_springs() {
            self.springs = carry_buffer(&self.springs, old, new, Vec3::ZERO);
        }
        if self.has_reference() {
            self.reference_overlap = carry_buffer(&self.reference_overlap, old, new, Real::NAN);
        }
    }
}

fn carry_buffer<T: Copy>(src: &[T], old: &NeighbourList, new: &NeighbourList, empty: T) -> Vec<T> {
    let mut dst = vec![empty; new.slots()];
    for i in 0..new.count.len() {
        let (a, b) = (old.row(i), new.row(i));
        let (mut p, mut q) = (0, 0);
        while p < a.len() && q < b.len() {
            match a[p].cmp(&b[q]) {
                std::cmp::Ordering::Less => p += 1,
                std::cmp::Ordering::Greater => q += 1,
                std::cmp::Ordering::Equal => {
                    dst[new.slot(i, q)] = src[old.slot(i, p)];
                    p += 1;
                    q += 1;
                }
            }
        }
    }
    dst
}
