//! Blobs: round trip, determinism, and rejection of every kind of damage
//! (truncation, bit flips with and without a fixed-up checksum, misaligned
//! buffers, bad header fields), plus hand-made invalid trees, each rejected
//! with its specific error.

use srdh_build::blob::{encode_blob, BlobBytes};
use srdh_build::sah::{build_sah, SahConfig};
use srdh_build::tree::Bvh;
use srdh_core::blob::{BLOB_ALIGN, FORMAT_VERSION, HEADER_LEN, MAGIC};
use srdh_core::{
    occluded, occluded_brute_force, occluded_counted, occluded_counted_wide, Axis, BlobError, BvhView,
    Kernel, Node, Ray, TreeError, Triangle, WideNode, WideTreeError, MAX_DEPTH,
};
use srdh_tests::{assert_agree, build, chain, layout, random_ray, random_soup, Rng};

fn aligned(bytes: &[u8]) -> BlobBytes {
    let mut blob = BlobBytes::with_capacity(bytes.len());
    blob.extend_from_slice(bytes);
    blob
}

/// Rewrite the header's CRC for the (possibly changed) payload.
fn fix_checksum(blob: &mut [u8]) {
    let crc = crc32fast::hash(&blob[HEADER_LEN..]);
    blob[24..28].copy_from_slice(&crc.to_le_bytes());
}

/// A small tree: a few triangles, several leaves, mixed kernels.
fn small_bvh() -> Bvh {
    soup_bvh(5, 7)
}

/// A tree over `count` random triangles (seed `seed`), leaves of at most
/// two, mixed kernels.
fn soup_bvh(seed: u64, count: usize) -> Bvh {
    let mut rng = Rng::new(seed);
    let triangles = random_soup(&mut rng, count, 4.0);
    let mut bvh = build(
        &triangles,
        &SahConfig {
            max_leaf_size: 2,
            ..SahConfig::default()
        },
    );
    bvh.set_kernels(|i, _| Kernel::ALL[i % 4]);
    bvh
}

#[test]
fn round_trip_keeps_the_tree_and_its_answers() {
    let mut rng = Rng::new(1);
    let triangles = random_soup(&mut rng, 2000, 10.0);
    let mut bvh = build(&triangles, &SahConfig::default());
    bvh.set_kernels(|i, _| Kernel::ALL[(i * 7) % 4]);
    let blob = encode_blob(bvh.view()).unwrap();
    assert_eq!(blob.as_ptr() as usize % BLOB_ALIGN, 0);
    assert_eq!(&blob[..8], &MAGIC);
    let view = BvhView::from_bytes(&blob).unwrap();
    assert_eq!(view.nodes(), bvh.nodes());
    assert_eq!(view.triangles(), bvh.triangles());
    assert_eq!(view.depth(), bvh.depth());
    // The view borrows the blob: no copy.
    let range = blob.as_ptr_range();
    assert!(range.contains(&view.nodes().as_ptr().cast()));
    assert!(range.contains(&view.triangles().as_ptr().cast()));
    // SAFETY: `blob` was just written by `encode_blob` and validated above.
    let unchecked = unsafe { BvhView::from_bytes_unchecked(&blob) }.unwrap();
    assert_eq!(unchecked.nodes(), bvh.nodes());
    assert_eq!(unchecked.triangles(), bvh.triangles());
    assert_eq!(unchecked.depth(), bvh.depth());
    let mut hits = 0;
    for _ in 0..2000 {
        let ray = random_ray(&mut rng, &triangles, 15.0);
        let hit = assert_agree(&view, &triangles, &ray);
        assert_eq!(occluded_counted(&bvh.view(), &ray), occluded_counted(&view, &ray));
        assert_eq!(occluded(&unchecked, &ray), hit);
        hits += usize::from(hit);
    }
    assert!(hits > 200 && hits < 1800, "{hits}");
}

#[test]
fn empty_tree_round_trips() {
    let bvh = build_sah(&[], &SahConfig::default()).unwrap();
    let blob = encode_blob(bvh.view()).unwrap();
    let view = BvhView::from_bytes(&blob).unwrap();
    assert!(view.is_empty());
    assert_eq!(view.depth(), 0);
    assert!(view.triangles().is_empty());
    let ray = Ray::new([0.0; 3], [1.0, 0.0, 0.0], 0.0, f32::INFINITY);
    assert_eq!(occluded_counted(&view, &ray), (false, Default::default()));
}

#[test]
fn blobs_are_deterministic_across_runs_and_thread_counts() {
    // Enough triangles for the parallel build paths to run.
    let mut rng = Rng::new(2);
    let triangles = random_soup(&mut rng, 40_000, 100.0);
    let config = SahConfig::default();
    let bvh = build(&triangles, &config);
    let first = encode_blob(bvh.view()).unwrap();
    assert_eq!(first.as_slice(), encode_blob(bvh.view()).unwrap().as_slice());
    let again = build(&triangles, &config);
    assert_eq!(first.as_slice(), encode_blob(again.view()).unwrap().as_slice());
    for threads in [1, 3] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let other = pool.install(|| build(&triangles, &config));
        let blob = pool.install(|| encode_blob(other.view()).unwrap());
        assert_eq!(first.as_slice(), blob.as_slice(), "{threads} threads");
    }
}

#[test]
fn every_truncation_is_rejected() {
    let blob = encode_blob(small_bvh().view()).unwrap();
    let len = blob.len();
    assert!(len > HEADER_LEN + 200, "{len}");
    for cut in 0..len {
        // A prefix of an aligned buffer is aligned.
        let err = BvhView::from_bytes(&blob[..cut]).unwrap_err();
        let needed = if cut < HEADER_LEN { HEADER_LEN } else { len };
        assert_eq!(
            err,
            BlobError::Truncated {
                needed: needed as u64,
                found: cut
            },
            "{cut}"
        );
    }
    assert!(BvhView::from_bytes(&blob).is_ok());
}

/// The error a corrupted byte at `offset` must produce (the checksum not
/// fixed up).
fn expect_for_offset(offset: usize, err: &BlobError) -> bool {
    match offset {
        0..8 => *err == BlobError::BadMagic,
        8..12 => matches!(
            err,
            BlobError::UnsupportedVersion {
                supported: FORMAT_VERSION,
                ..
            }
        ),
        12..16 => matches!(err, BlobError::BadByteOrderMark { .. }),
        28..64 => *err == BlobError::ReservedNotZero,
        16..24 => matches!(err, BlobError::Truncated { .. } | BlobError::TrailingBytes { .. }),
        _ => matches!(err, BlobError::ChecksumMismatch { .. }),
    }
}

#[test]
fn every_bit_flip_and_random_byte_is_rejected() {
    let blob = encode_blob(small_bvh().view()).unwrap();
    let mut copy = aligned(&blob);
    for offset in 0..blob.len() {
        for bit in 0..8 {
            copy[offset] ^= 1 << bit;
            let err = BvhView::from_bytes(&copy).unwrap_err();
            assert!(
                expect_for_offset(offset, &err),
                "bit {bit} of byte {offset}: {err:?}"
            );
            copy[offset] ^= 1 << bit;
        }
    }
    let mut rng = Rng::new(3);
    for _ in 0..5000 {
        let offset = rng.below(blob.len());
        let value = loop {
            let v = rng.next_u64() as u8;
            if v != blob[offset] {
                break v;
            }
        };
        copy[offset] = value;
        let err = BvhView::from_bytes(&copy).unwrap_err();
        assert!(
            expect_for_offset(offset, &err),
            "byte {offset} = {value}: {err:?}"
        );
        copy[offset] = blob[offset];
    }
    assert_eq!(copy.as_slice(), blob.as_slice());
}

/// With the checksum recomputed, a damaged payload must be rejected by rkyv or
/// the tree validator, or else be a valid tree that traces consistently.
fn check_fixed_up(copy: &mut BlobBytes, rays: &[Ray], tally: &mut [usize; 4]) {
    fix_checksum(copy);
    match BvhView::from_bytes(copy) {
        Ok(view) => {
            tally[0] += 1;
            for ray in rays {
                let (hit, stats) = occluded_counted(&view, ray);
                assert_eq!(hit, occluded_brute_force(view.triangles(), ray));
                assert_eq!(hit, occluded(&view, ray));
                assert!(stats.nodes <= view.nodes().len() as u64);
                let (wide_hit, wide) = occluded_counted_wide(&view, ray);
                assert_eq!(wide_hit, hit);
                assert!(wide.nodes <= view.wide_nodes().len() as u64);
            }
        }
        Err(BlobError::InvalidArchive) => tally[1] += 1,
        Err(BlobError::Tree(_)) => tally[2] += 1,
        Err(BlobError::DepthMismatch { .. } | BlobError::WideDepthMismatch { .. }) => tally[3] += 1,
        Err(other) => panic!("a payload change with a valid checksum gave {other:?}"),
    }
}

#[test]
fn payload_damage_with_a_valid_checksum_is_caught_or_harmless() {
    let bvh = small_bvh();
    let blob = encode_blob(bvh.view()).unwrap();
    let mut rng = Rng::new(4);
    let rays: Vec<Ray> = (0..24)
        .map(|_| random_ray(&mut rng, bvh.triangles(), 6.0))
        .collect();
    let mut copy = aligned(&blob);
    // [accepted, rkyv, tree, depth]
    let mut tally = [0usize; 4];
    for offset in HEADER_LEN..blob.len() {
        for bit in 0..8 {
            copy[offset] ^= 1 << bit;
            check_fixed_up(&mut copy, &rays, &mut tally);
            copy[offset] ^= 1 << bit;
        }
    }
    for _ in 0..3000 {
        let offset = rng.int(HEADER_LEN as i32, blob.len() as i32 - 1) as usize;
        copy[offset] = rng.next_u64() as u8;
        if rng.chance(0.3) {
            let other = rng.int(HEADER_LEN as i32, blob.len() as i32 - 1) as usize;
            copy[other] = rng.next_u64() as u8;
        }
        check_fixed_up(&mut copy, &rays, &mut tally);
        copy.as_mut_slice().copy_from_slice(&blob);
    }
    // Each line of defence was needed, and some changes (low bits of boxes
    // and vertices) are harmless.
    assert!(
        tally.iter().all(|&n| n > 0),
        "accepted, rkyv, tree, depth: {tally:?}"
    );
}

#[test]
fn misaligned_buffers_are_rejected() {
    let blob = encode_blob(small_bvh().view()).unwrap();
    let mut buffer = BlobBytes::with_capacity(blob.len() + BLOB_ALIGN);
    buffer.resize(blob.len() + BLOB_ALIGN, 0);
    for offset in 0..BLOB_ALIGN {
        buffer[offset..offset + blob.len()].copy_from_slice(&blob);
        let result = BvhView::from_bytes(&buffer[offset..offset + blob.len()]);
        if offset == 0 {
            assert!(result.is_ok());
        } else {
            assert_eq!(
                result.unwrap_err(),
                BlobError::Misaligned {
                    required: BLOB_ALIGN,
                    offset
                }
            );
        }
    }
}

#[test]
fn bad_header_fields_are_named() {
    let blob = encode_blob(small_bvh().view()).unwrap();
    let with = |at: usize, bytes: &[u8]| {
        let mut copy = aligned(&blob);
        copy[at..at + bytes.len()].copy_from_slice(bytes);
        BvhView::from_bytes(&copy).map(|_| ())
    };
    assert_eq!(with(0, b"SRDHBVH1"), Err(BlobError::BadMagic));
    assert_eq!(with(0, b"\0\0\0\0\0\0\0\0"), Err(BlobError::BadMagic));
    for version in [0, 1, FORMAT_VERSION + 1, u32::MAX] {
        assert_eq!(
            with(8, &version.to_le_bytes()),
            Err(BlobError::UnsupportedVersion {
                found: version,
                supported: FORMAT_VERSION
            })
        );
    }
    assert_eq!(with(8, &FORMAT_VERSION.to_le_bytes()), Ok(()));
    assert_eq!(
        with(12, &0x0A0B_0C0Du32.swap_bytes().to_le_bytes()),
        Err(BlobError::WrongEndianness)
    );
    // A big-endian writer would also have swapped the version.
    let mut swapped = aligned(&blob);
    swapped[8..12].copy_from_slice(&FORMAT_VERSION.to_be_bytes());
    swapped[12..16].copy_from_slice(&0x0A0B_0C0Du32.to_be_bytes());
    assert_eq!(
        BvhView::from_bytes(&swapped).map(|_| ()),
        Err(BlobError::WrongEndianness)
    );
    assert_eq!(with(28, &[0, 0, 1, 0]), Err(BlobError::ReservedNotZero));
    // A corrupt mark is named as such, with what was found.
    assert_eq!(
        with(12, &[0x0D, 0x0C, 0x0B, 0x0B]),
        Err(BlobError::BadByteOrderMark { found: 0x0B0B_0C0D })
    );
    assert!(BlobError::BadByteOrderMark { found: 0x0B0B_0C0D }
        .to_string()
        .contains("byte-order mark is 0x0b0b0c0d"));
    assert!(matches!(
        with(24, &[0; 4]),
        Err(BlobError::ChecksumMismatch { stored: 0, .. })
    ));
    for extra in [1, 3, 16, 1000] {
        let mut longer = aligned(&blob);
        longer.extend_from_slice(&vec![0u8; extra]);
        assert_eq!(
            BvhView::from_bytes(&longer).map(|_| ()),
            Err(BlobError::TrailingBytes {
                expected: blob.len() as u64,
                found: blob.len() + extra
            })
        );
    }
    let huge = (u64::MAX - 8).to_le_bytes();
    assert_eq!(
        with(16, &huge),
        Err(BlobError::Truncated {
            needed: u64::MAX,
            found: blob.len()
        })
    );
}

/// Where the node array sits in a blob.
fn node_offset(blob: &[u8], nodes: &[Node]) -> usize {
    let needle: &[u8] = bytemuck::cast_slice(nodes);
    blob.windows(needle.len())
        .position(|w| w == needle)
        .expect("nodes in the payload")
}

#[test]
fn invalid_trees_inside_valid_archives_are_rejected() {
    let bvh = small_bvh();
    let blob = encode_blob(bvh.view()).unwrap();
    let at = node_offset(&blob, bvh.nodes());
    let patched = |node: usize, f: &dyn Fn(&mut Node)| {
        let mut nodes = bvh.nodes().to_vec();
        f(&mut nodes[node]);
        let mut copy = aligned(&blob);
        copy[at..at + nodes.len() * 32].copy_from_slice(bytemuck::cast_slice(&nodes));
        fix_checksum(&mut copy);
        BvhView::from_bytes(&copy).map(|_| ())
    };
    assert_eq!(patched(0, &|_| {}), Ok(()));
    assert_eq!(
        patched(0, &|n| n.index = 0),
        Err(BlobError::Tree(TreeError::ChildOutOfOrder {
            node: 0,
            found: 0,
            expected: 1
        }))
    );
    assert_eq!(
        patched(0, &|n| n.meta |= 0b1100),
        Err(BlobError::Tree(TreeError::BadAxis { node: 0 }))
    );
    // The archived depths come last in the payload: binary, then wide.
    let depth_at = blob.len() - 8;
    assert_eq!(blob[depth_at..depth_at + 4], bvh.depth().to_le_bytes());
    let wide_depth = bvh.view().wide_depth();
    assert_eq!(blob[depth_at + 4..], wide_depth.to_le_bytes());
    let mut copy = aligned(&blob);
    copy[depth_at..depth_at + 4].copy_from_slice(&(bvh.depth() + 1).to_le_bytes());
    fix_checksum(&mut copy);
    assert_eq!(
        BvhView::from_bytes(&copy).map(|_| ()),
        Err(BlobError::DepthMismatch {
            stored: bvh.depth() + 1,
            actual: bvh.depth()
        })
    );
    let mut copy = aligned(&blob);
    copy[depth_at + 4..].copy_from_slice(&(wide_depth + 1).to_le_bytes());
    fix_checksum(&mut copy);
    assert_eq!(
        BvhView::from_bytes(&copy).map(|_| ()),
        Err(BlobError::WideDepthMismatch {
            stored: wide_depth + 1,
            actual: wide_depth
        })
    );
}

#[test]
fn invalid_wide_trees_inside_valid_archives_are_rejected() {
    let bvh = soup_bvh(6, 40);
    let blob = encode_blob(bvh.view()).unwrap();
    let wide = bvh.wide_nodes();
    assert!(wide.len() >= 3, "{}", wide.len());
    // The wide array opens the payload.
    let at = HEADER_LEN;
    assert_eq!(&blob[at..at + 128], bytemuck::bytes_of(&wide[0]));
    let patched = |node: usize, f: &dyn Fn(&mut WideNode)| {
        let mut nodes = wide.to_vec();
        f(&mut nodes[node]);
        let mut copy = aligned(&blob);
        copy[at..at + nodes.len() * 128].copy_from_slice(bytemuck::cast_slice(&nodes));
        fix_checksum(&mut copy);
        BvhView::from_bytes(&copy).map(|_| ())
    };
    let wide_error = |e: WideTreeError| Err(BlobError::Tree(TreeError::Wide(e)));
    assert_eq!(patched(0, &|_| {}), Ok(()));
    assert_eq!(
        patched(0, &|n| n.order[3] = 0b00_00_01_10),
        wide_error(WideTreeError::BadOrder { node: 0, octant: 3 })
    );
    assert_eq!(
        patched(0, &|n| n.arity = 5),
        wide_error(WideTreeError::BadArity { node: 0 })
    );
    assert_eq!(
        patched(0, &|n| n.arity = 0),
        wide_error(WideTreeError::BadArity { node: 0 })
    );
    assert_eq!(
        patched(0, &|n| n.reserved[2] = 1),
        wide_error(WideTreeError::ReservedNotZero { node: 0 })
    );
    let binary_nodes = bvh.nodes().len();
    assert_eq!(
        patched(1, &|n| n.binary = binary_nodes as u32),
        wide_error(WideTreeError::BinaryOutOfRange {
            node: 1,
            binary: binary_nodes as u32,
            count: binary_nodes
        })
    );
    // Every wide node stands for the binary node whose triangles it covers
    // (children follow their parent: a reverse sweep sees them first).
    let ranges = bvh.subtree_ranges();
    let mut covered = vec![(0u32, 0u32); wide.len()];
    for w in (0..wide.len()).rev() {
        let node = &wide[w];
        let slot_range = |s: usize| match node.slot_count(s) {
            0 => covered[node.slot_index(s) as usize],
            count => (node.slot_index(s), node.slot_index(s) + count),
        };
        covered[w] = (slot_range(0).0, slot_range(usize::from(node.arity) - 1).1);
        assert_eq!(covered[w], ranges[node.binary as usize], "wide node {w}");
    }
    assert_eq!(
        patched(0, &|n| n.bounds[0][0] = f32::NAN),
        wide_error(WideTreeError::BadBounds { node: 0, slot: 0 })
    );
    // An inner child's slot box shrunk below its children's boxes.
    let (parent, slot) = (0..wide[0].arity as usize)
        .find(|&s| wide[0].slot_count(s) == 0)
        .map(|s| (0, s))
        .expect("an inner child of the root");
    let child = wide[parent].slot_index(slot);
    assert_eq!(
        patched(parent, &|n| n.bounds[1][slot] = n.bounds[0][slot]),
        wide_error(WideTreeError::ChildOutsideParent { node: child })
    );
    assert_eq!(
        patched(parent, &|n| n.child[slot] += 1),
        wide_error(WideTreeError::ChildOutOfOrder {
            node: 0,
            found: child + 1,
            expected: 1
        })
    );
    // A leaf slot's triangles outside the box it gives them.
    let (node, slot) = (0..wide.len())
        .find_map(|n| {
            (0..wide[n].arity as usize)
                .find(|&s| wide[n].slot_count(s) > 0)
                .map(|s| (n, s))
        })
        .expect("a leaf slot");
    let first = wide[node].slot_index(slot);
    assert!(matches!(
        patched(node, &|n| n.bounds[1][slot] = n.bounds[0][slot] - 1.0),
        Err(BlobError::Tree(TreeError::Wide(
            WideTreeError::BadBounds { .. } | WideTreeError::TriangleOutsideLeaf { .. }
        )))
    ));
    assert_eq!(
        patched(node, &|n| n.child[slot] += 1),
        wide_error(WideTreeError::LeafOutOfOrder {
            node: node as u32,
            found: first + 1,
            expected: first
        })
    );
    if wide[node].arity < 4 {
        let empty = wide[node].arity as usize;
        assert_eq!(
            patched(node, &|n| n.child[empty] = 1),
            wide_error(WideTreeError::SlotNotEmpty {
                node: node as u32,
                slot: empty as u8
            })
        );
    }
}

// Hand-made trees.

/// Root over `[0, 2] × [0, 1]²`, split on x into a leaf per unit cube, one
/// triangle each.
fn base_tree() -> (Vec<Node>, Vec<Triangle>) {
    let nodes = vec![
        Node::inner([0.0; 3], [2.0, 1.0, 1.0], 1, Axis::X, Kernel::LeftFirst),
        Node::leaf([0.0; 3], [1.0; 3], 0, 1),
        Node::leaf([1.0, 0.0, 0.0], [2.0, 1.0, 1.0], 1, 1),
    ];
    let triangles = vec![
        Triangle::new([0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 1.0]),
        Triangle::new([1.0, 0.0, 0.0], [2.0, 0.0, 0.0], [1.0, 1.0, 1.0]),
    ];
    (nodes, triangles)
}

fn check(nodes: &[Node], triangles: &[Triangle]) -> Result<u32, TreeError> {
    BvhView::new(nodes, triangles).map(|v| v.depth())
}

/// `base_tree` with one change.
fn broken(f: impl FnOnce(&mut Vec<Node>, &mut Vec<Triangle>)) -> Result<u32, TreeError> {
    let (mut nodes, mut triangles) = base_tree();
    f(&mut nodes, &mut triangles);
    check(&nodes, &triangles)
}

#[test]
fn hand_made_trees_get_the_specific_error() {
    let (nodes, triangles) = base_tree();
    assert_eq!(check(&nodes, &triangles), Ok(2));
    let whole = [0.0f32; 3];
    let cube = |n: f32| [n; 3];

    // A cycle: the root's children are the root itself.
    assert_eq!(
        broken(|n, _| n[0].index = 0),
        Err(TreeError::ChildOutOfOrder {
            node: 0,
            found: 0,
            expected: 1
        })
    );
    // A deeper cycle: node 1's children are its own pair.
    let tris3 = vec![Triangle::new(whole, [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]); 3];
    let cycle = [
        Node::inner(whole, cube(1.0), 1, Axis::Y, Kernel::LeftFirst),
        Node::inner(whole, cube(1.0), 1, Axis::Y, Kernel::LeftFirst),
        Node::leaf(whole, cube(1.0), 2, 1),
        Node::leaf(whole, cube(1.0), 0, 1),
        Node::leaf(whole, cube(1.0), 1, 1),
    ];
    assert_eq!(
        check(&cycle, &tris3),
        Err(TreeError::ChildOutOfOrder {
            node: 1,
            found: 1,
            expected: 3
        })
    );
    // A shared subtree: nodes 1 and 2 both claim the pair at 3.
    let tris4 = vec![Triangle::new(whole, [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]); 4];
    let shared = [
        Node::inner(whole, cube(1.0), 1, Axis::Z, Kernel::RightFirst),
        Node::inner(whole, cube(1.0), 3, Axis::Z, Kernel::RightFirst),
        Node::inner(whole, cube(1.0), 3, Axis::Z, Kernel::RightFirst),
        Node::leaf(whole, cube(1.0), 0, 1),
        Node::leaf(whole, cube(1.0), 1, 1),
        Node::leaf(whole, cube(1.0), 2, 1),
        Node::leaf(whole, cube(1.0), 3, 1),
    ];
    assert_eq!(
        check(&shared, &tris4),
        Err(TreeError::ChildOutOfOrder {
            node: 2,
            found: 3,
            expected: 5
        })
    );
    // Children past the end of the array.
    assert_eq!(
        broken(|n, _| {
            n.pop();
        }),
        Err(TreeError::ChildOutOfRange { node: 0, index: 1 })
    );
    // Leaf ranges: past the end, overlapping, with a gap, not covering all.
    assert_eq!(
        broken(|n, _| n[2].meta = 2 << 4),
        Err(TreeError::LeafOutOfRange { node: 2 })
    );
    assert_eq!(
        broken(|n, _| n[2].meta = srdh_core::MAX_LEAF_TRIANGLES << 4),
        Err(TreeError::LeafOutOfRange { node: 2 })
    );
    assert_eq!(
        check(&[Node::leaf(whole, cube(2.0), 0, 3)], &triangles),
        Err(TreeError::LeafOutOfRange { node: 0 })
    );
    assert_eq!(
        broken(|n, t| {
            n[1].meta = 2 << 4;
            t.insert(1, t[0]);
        }),
        Err(TreeError::LeafOutOfOrder {
            node: 2,
            found: 1,
            expected: 2
        })
    );
    assert_eq!(
        broken(|n, t| {
            n[2].index = 2;
            t.insert(1, t[0]);
        }),
        Err(TreeError::LeafOutOfOrder {
            node: 2,
            found: 2,
            expected: 1
        })
    );
    assert_eq!(
        broken(|_, t| t.push(t[1])),
        Err(TreeError::UncoveredTriangles { covered: 2, count: 3 })
    );
    // Bits: axis 3 on an inner node; kernel or axis bits on a leaf.
    assert_eq!(
        broken(|n, _| n[0].meta |= 0b1100),
        Err(TreeError::BadAxis { node: 0 })
    );
    assert_eq!(
        broken(|n, _| n[1].meta |= 0b01),
        Err(TreeError::LeafFlagsSet { node: 1 })
    );
    assert_eq!(
        broken(|n, _| n[2].meta |= 0b10),
        Err(TreeError::LeafFlagsSet { node: 2 })
    );
    assert_eq!(
        broken(|n, _| n[1].meta |= 0b0100),
        Err(TreeError::LeafFlagsSet { node: 1 })
    );
    // Every kernel and the other axes are fine on the inner node.
    for kernel in Kernel::ALL {
        for axis in [Axis::X, Axis::Y, Axis::Z] {
            assert_eq!(
                broken(|n, _| n[0] = Node::inner(n[0].min, n[0].max, 1, axis, kernel)),
                Ok(2)
            );
        }
    }
    // Bounds: NaN, infinite, inverted; a child outside its parent.
    assert_eq!(
        broken(|n, _| n[0].min[1] = f32::NAN),
        Err(TreeError::BadBounds { node: 0 })
    );
    assert_eq!(
        broken(|n, _| n[1].max[2] = f32::NAN),
        Err(TreeError::BadBounds { node: 1 })
    );
    assert_eq!(
        broken(|n, _| n[2].max[0] = f32::INFINITY),
        Err(TreeError::BadBounds { node: 2 })
    );
    assert_eq!(
        broken(|n, _| n[0].min[0] = f32::NEG_INFINITY),
        Err(TreeError::BadBounds { node: 0 })
    );
    assert_eq!(
        broken(|n, _| n[2].min[0] = 2.5),
        Err(TreeError::BadBounds { node: 2 })
    );
    assert_eq!(
        broken(|n, _| n[1].min[0] = -0.5),
        Err(TreeError::ChildOutsideParent { node: 1 })
    );
    assert_eq!(
        broken(|n, _| n[2].max[1] = 1.5),
        Err(TreeError::ChildOutsideParent { node: 2 })
    );
    // Triangles: outside their leaf (though inside the root), non-finite.
    assert_eq!(
        broken(|_, t| t.swap(0, 1)),
        Err(TreeError::TriangleOutsideLeaf { triangle: 0, node: 1 })
    );
    assert_eq!(
        broken(|_, t| t[1].v[2][2] = 1.01),
        Err(TreeError::TriangleOutsideLeaf { triangle: 1, node: 2 })
    );
    assert_eq!(
        broken(|_, t| t[1].v[0][0] = f32::NAN),
        Err(TreeError::NonFiniteTriangle { triangle: 1 })
    );
    // Empty on one side only; nodes the root does not reach.
    assert_eq!(
        check(&[], &triangles),
        Err(TreeError::EmptyMismatch {
            nodes: 0,
            triangles: 2
        })
    );
    assert_eq!(
        check(&nodes, &[]),
        Err(TreeError::EmptyMismatch {
            nodes: 3,
            triangles: 0
        })
    );
    assert_eq!(check(&[], &[]), Ok(0));
    assert_eq!(
        broken(|n, _| n[0] = Node::leaf(n[0].min, n[0].max, 0, 2)),
        Err(TreeError::UnreachableNodes { reached: 1, count: 3 })
    );
    assert_eq!(
        broken(|n, _| n.push(n[1])),
        Err(TreeError::UnreachableNodes { reached: 0, count: 4 })
    );
}

#[test]
fn depth_is_capped_at_max_depth_and_the_deepest_tree_traces() {
    let triangle = Triangle::new([0.0, 0.0, 0.5], [1.0, 0.0, 0.5], [0.0, 1.0, 0.5]);
    let miss = Ray::new([0.9, 0.9, -1.0], [0.0, 0.0, 1.0], 0.0, f32::INFINITY);
    let hit = Ray::new([0.1, 0.1, -1.0], [0.0, 0.0, 1.0], 0.0, f32::INFINITY);
    for inner_left in [true, false] {
        for kernel in Kernel::ALL {
            // MAX_DEPTH − 1 inner nodes: MAX_DEPTH levels, the most allowed.
            let deepest = layout(&chain(MAX_DEPTH - 1, inner_left, kernel), [0.0; 3], [1.0; 3]);
            let triangles = vec![triangle; MAX_DEPTH];
            let view = BvhView::new(&deepest, &triangles).unwrap();
            assert_eq!(view.depth() as usize, MAX_DEPTH);
            // A miss through every box visits every node, with the most
            // pending children when the inner child is visited first.
            let (answer, stats) = occluded_counted(&view, &miss);
            assert!(!answer);
            assert_eq!(stats.nodes, deepest.len() as u64);
            assert_eq!(stats.triangles, MAX_DEPTH as u64);
            assert!(!assert_agree(&view, &triangles, &miss));
            assert!(assert_agree(&view, &triangles, &hit));
            // One more level is too deep.
            let too_deep = layout(&chain(MAX_DEPTH, inner_left, kernel), [0.0; 3], [1.0; 3]);
            let triangles = vec![triangle; MAX_DEPTH + 1];
            assert_eq!(
                BvhView::new(&too_deep, &triangles).unwrap_err(),
                TreeError::TooDeep { limit: MAX_DEPTH }
            );
        }
    }
}
