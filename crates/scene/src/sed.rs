//! Scene edit distance (docs/spec.md §5): the least number of objects to move to turn one
//! scene into another, container identities free.

use crate::Scene;
use consor_knowledge::ObjectId;
use pathfinding::kuhn_munkres::kuhn_munkres;
use pathfinding::matrix::Matrix;

/// Size of the multiset intersection of two object lists.
pub fn intersection_size(a: &[ObjectId], b: &[ObjectId]) -> usize {
    let mut a = a.to_vec();
    let mut b = b.to_vec();
    a.sort_unstable();
    b.sort_unstable();
    let (mut i, mut j, mut n) = (0, 0, 0);
    while i < a.len() && j < b.len() {
        match a[i].cmp(&b[j]) {
            std::cmp::Ordering::Less => i += 1,
            std::cmp::Ordering::Greater => j += 1,
            std::cmp::Ordering::Equal => {
                n += 1;
                i += 1;
                j += 1;
            }
        }
    }
    n
}

/// The Hungarian assignment of the containers of `a` to those of `b` that keeps the
/// most objects in place: (objects kept, matched container of `b` for each of `a`).
fn assignment(a: &[Vec<ObjectId>], b: &[Vec<ObjectId>]) -> (usize, Vec<usize>) {
    assert_eq!(a.len(), b.len(), "matching needs equal container counts");
    if a.is_empty() {
        return (0, Vec::new());
    }
    let k = a.len();
    let weights: Vec<i64> = a
        .iter()
        .flat_map(|ca| b.iter().map(move |cb| intersection_size(ca, cb) as i64))
        .collect();
    let matrix = Matrix::from_vec(k, k, weights).expect("k × k weights");
    let (total, matching) = kuhn_munkres(&matrix);
    (total as usize, matching)
}

/// The largest number of objects that stay put under the best one-to-one matching of
/// the containers of `a` to those of `b` (Hungarian assignment). Both must have the
/// same number of containers.
pub fn matched_objects(a: &[Vec<ObjectId>], b: &[Vec<ObjectId>]) -> usize {
    assignment(a, b).0
}

/// The best one-to-one matching of [`matched_objects`]: `matching[i]` is the container
/// of `b` that container `i` of `a` is matched to.
pub fn container_matching(a: &[Vec<ObjectId>], b: &[Vec<ObjectId>]) -> Vec<usize> {
    assignment(a, b).1
}

/// Scene edit distance; `None` (infinite) when the scenes have different numbers of
/// containers or different object multisets.
pub fn scene_edit_distance(a: &Scene, b: &Scene) -> Option<usize> {
    if a.num_containers() != b.num_containers() {
        return None;
    }
    let mut oa = a.objects().to_vec();
    let mut ob = b.objects().to_vec();
    oa.sort_unstable();
    ob.sort_unstable();
    if oa != ob {
        return None;
    }
    let stay =
        matched_objects(a.containers(), b.containers()) + intersection_size(a.table(), b.table());
    Some(oa.len() - stay)
}
