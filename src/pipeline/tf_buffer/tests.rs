//! Unit tests of the transform buffer: composition, stamps, refusals and retention.

use super::*;
use crate::msgs::{Header, Quaternion as Q, Time, Transform, Vector3};

fn tf(parent: &str, child: &str, xyz: [f64; 3], q: [f64; 4], ns: i64) -> TransformStamped {
    TransformStamped {
        header: Header { stamp: Time::from_nanos(ns), frame_id: parent.into() },
        child_frame_id: child.into(),
        transform: Transform {
            translation: Vector3 { x: xyz[0], y: xyz[1], z: xyz[2] },
            rotation: Q { x: q[0], y: q[1], z: q[2], w: q[3] },
        },
    }
}
const ID: [f64; 4] = [0.0, 0.0, 0.0, 1.0];

#[test]
fn composes_a_chain_and_reports_the_oldest_and_newest_dynamic_stamps() {
    let mut b = TfBuffer::new("world");
    b.insert(&tf("world", "base", [1.0, 0.0, 0.0], ID, 0), true).unwrap();
    let s = std::f64::consts::FRAC_1_SQRT_2;
    b.insert(&tf("base", "a", [0.0, 1.0, 0.0], [0.0, 0.0, s, s], 20), false).unwrap();
    b.insert(&tf("a", "b", [1.0, 0.0, 0.0], ID, 10), false).unwrap();
    let p = b.lookup("b").unwrap();
    // b's origin: world <- base (+x) <- a (+y, yaw 90°) <- b (+x in a = +y in base).
    assert!((p.pose.translation.vector - nalgebra::Vector3::new(1.0, 2.0, 0.0)).norm() < 1e-15);
    assert_eq!(p.stamps, Some(StampRange { oldest: 10, newest: 20 }));
    assert_eq!(b.lookup("base").unwrap().stamps, None);
}

#[test]
fn stamps_above_the_common_ancestor_do_not_count() {
    // map -> odom post-dated 1 s (as AMCL does), odom -> base fresh, base -> arm fresh: the
    // arm in base's frame uses only base -> arm.
    let mut b = TfBuffer::new("base");
    b.insert(&tf("map", "odom", [1.0, 0.0, 0.0], ID, 2_000), false).unwrap();
    b.insert(&tf("odom", "base", [0.0, 1.0, 0.0], ID, 1_000), false).unwrap();
    b.insert(&tf("base", "arm", [0.0, 0.0, 1.0], ID, 900), false).unwrap();
    let p = b.lookup("arm").unwrap();
    assert!((p.pose.translation.vector - nalgebra::Vector3::new(0.0, 0.0, 1.0)).norm() < 1e-15);
    assert_eq!(p.stamps, Some(StampRange { oldest: 900, newest: 900 }));
    // An obstacle in map: through map, so both sides' transforms count.
    let m = b.lookup("map").unwrap();
    assert!((m.pose.translation.vector - nalgebra::Vector3::new(-1.0, -1.0, 0.0)).norm() < 1e-15);
    assert_eq!(m.stamps, Some(StampRange { oldest: 1_000, newest: 2_000 }));
}

#[test]
fn looks_up_through_a_common_root_when_the_fixed_frame_is_not_the_root() {
    let mut b = TfBuffer::new("base");
    b.insert(&tf("world", "base", [1.0, 0.0, 0.0], ID, 5), false).unwrap();
    b.insert(&tf("world", "table", [0.0, 2.0, 0.0], ID, 7), false).unwrap();
    let p = b.lookup("table").unwrap();
    assert!((p.pose.translation.vector - nalgebra::Vector3::new(-1.0, 2.0, 0.0)).norm() < 1e-15);
    assert_eq!(p.stamps, Some(StampRange { oldest: 5, newest: 7 }));
}

#[test]
fn rejects_bad_transforms_and_keeps_the_previous_one() {
    let mut b = TfBuffer::new("world");
    b.insert(&tf("world", "a", [1.0, 0.0, 0.0], ID, 1), false).unwrap();
    let bad = [
        tf("world", "a", [f64::NAN, 0.0, 0.0], ID, 1),
        tf("world", "a", [0.0; 3], [0.0; 4], 1),
        tf("world", "a", [0.0; 3], [0.0, 0.0, 0.0, 2.0], 1),
        tf("", "a", [0.0; 3], ID, 1),
        tf("a", "a", [0.0; 3], ID, 1),
        tf("world", "a", [1e308, 0.0, 0.0], ID, 2),
        tf("world", "a", [0.0; 3], ID, 0),
        tf("world", "a", [0.0; 3], ID, -5),
    ];
    for t in &bad {
        assert!(b.insert(t, false).is_err(), "{t:?}");
    }
    assert_eq!(b.lookup("a").unwrap().pose.translation.x, 1.0);
}

/// Review finding: a refusal for the frame ids (an empty parent, a parent too long, a
/// transform to itself) was counted as superseding the held transform without marking it,
/// so an update was published with nothing changed. Such a message says nothing reliable
/// about its child: neither counted nor marked now. A refused value is both.
#[test]
fn a_refused_frame_id_neither_counts_nor_marks_a_superseded_transform() {
    for bad_parent in ["", "a", &"p".repeat(MAX_FRAME_ID_BYTES + 1)] {
        let mut b = TfBuffer::new("world");
        b.insert(&tf("world", "a", [1.0, 0.0, 0.0], ID, 1), false).unwrap();
        let u = b.apply_at(&TFMessage { transforms: vec![tf(bad_parent, "a", [0.0; 3], ID, 2)] }, false, None);
        assert_eq!((u.rejected_count, u.superseded), (1, 0), "{bad_parent:.8}: {u:?}");
        assert!(b.lookup("a").unwrap().superseded.is_none(), "{bad_parent:.8}");
    }
    let mut b = TfBuffer::new("world");
    b.insert(&tf("world", "a", [1.0, 0.0, 0.0], ID, 1), false).unwrap();
    let u = b.apply_at(&TFMessage { transforms: vec![tf("world", "a", [f64::NAN, 0.0, 0.0], ID, 2)] }, false, None);
    assert_eq!((u.rejected_count, u.superseded), (1, 1), "{u:?}");
    assert!(b.lookup("a").unwrap().superseded.as_ref().is_some_and(|s| s.frame == "a"));
}

/// Beyond the coordinate range but not overflowing: held, and refused only where a pose is
/// composed of it; above the common ancestor it is never composed.
#[test]
fn a_transform_beyond_the_range_is_refused_where_it_is_composed() {
    let mut b = TfBuffer::new("base");
    b.insert(&tf("earth", "map", [6.4e6, 0.0, 0.0], ID, 1), false).unwrap();
    b.insert(&tf("map", "base", [1.0, 0.0, 0.0], ID, 1), false).unwrap();
    b.insert(&tf("base", "a", [0.0, 0.0, -2e6], ID, 1), false).unwrap();
    b.insert(&tf("base", "c", [0.0, 0.5, 0.0], ID, 1), false).unwrap();
    assert_eq!(b.lookup("c").unwrap().pose.translation.y, 0.5);
    let e = b.lookup("a").unwrap_err();
    assert!(matches!(&e, LookupError::OutOfRange { child, .. } if child == "a"), "{e:?}");
    assert!(e.to_string().contains("coordinate range"), "{e}");
    assert!(matches!(b.lookup("earth"), Err(LookupError::OutOfRange { .. })), "the far frame itself is composed of it");
}

#[test]
fn out_of_order_is_dropped_and_a_big_jump_back_is_taken() {
    let mut b = TfBuffer::new("world");
    b.insert(&tf("world", "a", [1.0, 0.0, 0.0], ID, 5_000_000_000), false).unwrap();
    assert!(matches!(
        b.insert(&tf("world", "a", [2.0, 0.0, 0.0], ID, 4_500_000_000), false),
        Err(TfRejected::OutOfOrder { .. })
    ));
    assert_eq!(b.out_of_order_count(), 1);
    assert_eq!(b.insert(&tf("world", "a", [3.0, 0.0, 0.0], ID, 1_000_000_000), false), Ok(true));
    assert_eq!(b.lookup("a").unwrap().pose.translation.x, 3.0);
}

#[test]
fn refuses_loops_and_names_unconnected_frames() {
    let mut b = TfBuffer::new("world");
    b.insert(&tf("world", "a", [0.0; 3], ID, 1), false).unwrap();
    b.insert(&tf("a", "b", [0.0; 3], ID, 1), false).unwrap();
    assert!(matches!(b.insert(&tf("b", "world", [0.0; 3], ID, 1), false), Err(TfRejected::Loop { .. })));
    b.insert(&tf("other", "c", [0.0; 3], ID, 1), false).unwrap();
    assert!(matches!(b.lookup("c"), Err(LookupError::NotConnected { .. })));
    assert!(matches!(b.lookup("nope"), Err(LookupError::Unknown { .. })));
}

#[test]
fn static_transforms_may_be_stamped_zero_dynamic_ones_may_not() {
    let mut b = TfBuffer::new("world");
    assert_eq!(b.insert(&tf("world", "s", [1.0, 0.0, 0.0], ID, 0), true), Ok(false));
    assert!(matches!(
        b.insert(&tf("world", "d", [1.0, 0.0, 0.0], ID, 0), false),
        Err(TfRejected::Undated { stamp_ns: 0, .. })
    ));
    assert_eq!(b.refused_counts().get("undated"), Some(&1));
}

#[test]
fn a_reparented_needed_frame_releases_its_old_ancestors_and_spares_stay_bounded() {
    let mut b = TfBuffer::for_frames("base", ["arm".to_string()]);
    b.insert(&tf("base", "arm", [0.0; 3], ID, 1), false).unwrap();
    b.insert(&tf("old_parent", "base", [0.0; 3], ID, 1), false).unwrap();
    assert_eq!(b.spare_frame_count(), 0, "base's parent is needed: base is");
    // base moves under a new parent: old_parent's own transform is no longer needed.
    b.insert(&tf("grand", "old_parent", [0.0; 3], ID, 1), false).unwrap();
    assert_eq!(b.spare_frame_count(), 0);
    b.insert(&tf("new_parent", "base", [0.0; 3], ID, 2), false).unwrap();
    assert_eq!(b.spare_frame_count(), 1, "old_parent -> grand is spare now");
    for i in 0..(MAX_SPARE_TF_FRAMES + 10) {
        let _ = b.insert(&tf("x", &format!("junk{i}"), [0.0; 3], ID, 1), false);
    }
    assert_eq!(b.spare_frame_count(), MAX_SPARE_TF_FRAMES);
    assert_eq!(b.refused_counts().get("not_needed"), Some(&11));
    assert!(b.lookup("arm").is_ok());
}

#[test]
fn over_long_frame_ids_are_refused_and_never_quoted_whole() {
    let mut b = TfBuffer::new("world");
    let long = "n".repeat(1 << 20);
    let e = b.insert(&tf("world", &long, [0.0; 3], ID, 1), false).unwrap_err();
    assert!(matches!(e, TfRejected::FrameIdTooLong { which: "child", length: 1048576, .. }), "{e:?}");
    assert!(e.to_string().len() < 400, "{}", e.to_string().len());
    assert_eq!(b.frame_count(), 0);
    let e = b.lookup(&long).unwrap_err();
    assert!(e.to_string().len() < 400);
}

#[test]
fn a_post_dated_transform_holds_back_only_others_stamped_ahead_of_the_clock() {
    let mut b = TfBuffer::new("world");
    let now = 10_000_000_000;
    b.insert_at(&tf("world", "a", [1.0, 0.0, 0.0], ID, now + 490_000_000), false, Some(now)).unwrap();
    // Both ahead of the clock (a publisher whose clock runs ahead): ordered by stamp.
    assert!(matches!(
        b.insert_at(&tf("world", "a", [2.0, 0.0, 0.0], ID, now + 400_000_000), false, Some(now + 10)),
        Err(TfRejected::OutOfOrder { .. })
    ));
    // Stamped at or before the clock: current, taken.
    assert_eq!(
        b.insert_at(&tf("world", "a", [3.0, 0.0, 0.0], ID, now + 5_000_000), false, Some(now + 10_000_000)),
        Ok(false)
    );
    assert_eq!(b.lookup("a").unwrap().pose.translation.x, 3.0);
    // Without a clock: by stamp alone, as before.
    let mut c = TfBuffer::new("world");
    c.insert(&tf("world", "a", [1.0, 0.0, 0.0], ID, now + 490_000_000), false).unwrap();
    assert!(c.insert(&tf("world", "a", [3.0, 0.0, 0.0], ID, now + 5_000_000), false).is_err());
}
