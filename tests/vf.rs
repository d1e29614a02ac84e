//! Virtual fingers (SPEC §4) against values computed by hand, invariances, degenerate input,
//! and property tests over random contact sets.
use graspmap::vf::*;
use proptest::prelude::*;

fn c(p: [f64; 3], n: [f64; 3]) -> Contact {
    Contact {
        position: p,
        normal: n,
        force: None,
    }
}
fn finger(name: &str, cs: Vec<Contact>) -> FingerContacts {
    FingerContacts {
        finger: name.into(),
        contacts: cs,
    }
}
fn set(f: Vec<FingerContacts>) -> ContactSet {
    ContactSet {
        version: 1,
        frame: "object".into(),
        fingers: f,
    }
}

#[test]
fn two_parallel_fingers_form_one_vf() {
    let d = decompose(&set(vec![
        finger("a", vec![c([0.0, 0.0, 0.0], [1.0, 0.0, 0.0])]),
        finger("b", vec![c([0.0, 0.01, 0.0], [1.0, 0.0, 0.0])]),
    ]))
    .unwrap();
    assert_eq!(d.vfs.len(), 1);
    assert!((d.c_eff - 1.0).abs() < 1e-12);
    assert_eq!(d.vfs[0].fingers, vec!["a", "b"]);
    // Mean position of the contacts, averaged normal.
    assert!((d.vfs[0].position[1] - 0.005).abs() < 1e-12);
}

#[test]
fn palm_opposed_to_four_parallel_fingers_gives_two_vfs() {
    let fingers = ["index", "middle", "ring", "little"];
    let mut fs: Vec<FingerContacts> = fingers
        .iter()
        .enumerate()
        .map(|(i, n)| finger(n, vec![c([0.05, i as f64 * 0.02, 0.0], [-1.0, 0.0, 0.0])]))
        .collect();
    fs.push(finger("palm", vec![c([-0.03, 0.03, 0.0], [1.0, 0.0, 0.0])]));
    let d = decompose(&set(fs)).unwrap();
    assert_eq!(d.vfs.len(), 2, "{d}");
    let groups: Vec<Vec<String>> = d.vfs.iter().map(|v| v.fingers.clone()).collect();
    assert!(groups.contains(&vec!["palm".to_string()]));
    assert!(groups.contains(&vec![
        "index".into(),
        "little".into(),
        "middle".into(),
        "ring".into()
    ]));
    // Hand value: C_palm = 1, C_fingers = 1 -> C_eff = (1·1/2!)^(1/2) = sqrt(1/2).
    assert!((d.c_eff - 0.5f64.sqrt()).abs() < 1e-12, "{}", d.c_eff);
    assert_eq!(d.partitions_evaluated, 52);
}

#[test]
fn opposite_forces_have_zero_coupling_and_perpendicular_half() {
    assert_eq!(coupling([1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]), 0.0);
    assert!((coupling([1.0, 0.0, 0.0], [0.0, 2.0, 0.0]) - 0.5).abs() < 1e-15);
    assert!((coupling([1.0, 0.0, 0.0], [3.0, 0.0, 0.0]) - 1.0).abs() < 1e-15);
}

#[test]
fn c_eff_of_a_given_partition_matches_hand_computation() {
    // Forces at 0°, 60°, 90° and 180° in the xy plane.
    let dirs =
        [0.0f64, 60.0, 90.0, 180.0].map(|d| [d.to_radians().cos(), d.to_radians().sin(), 0.0]);
    let mut m = vec![vec![1.0; 4]; 4];
    for i in 0..4 {
        for j in 0..4 {
            if i != j {
                m[i][j] = coupling(dirs[i], dirs[j]);
            }
        }
    }
    // m01 = (1+cos60)/2 = 0.75, m02 = 0.5, m12 = (1+cos30)/2, m3x: cos180 = -1 -> 0 with 0; cos120 -> 0.25 with 1; cos90 -> 0.5 with 2.
    let m12 = (1.0 + 30f64.to_radians().cos()) / 2.0;
    assert!(
        (m[0][1] - 0.75).abs() < 1e-12
            && (m[1][2] - m12).abs() < 1e-12
            && (m[1][3] - 0.25).abs() < 1e-12
    );
    // Partition {0,1,2} {3}: C1 = (0.75·0.5·m12)^(1/3), C2 = 1, C_eff = (C1/2)^(1/2).
    let c1 = (0.75 * 0.5 * m12).powf(1.0 / 3.0);
    let expect = (c1 * 1.0 / 2.0).sqrt();
    assert!((c_eff(&m, &[0, 0, 0, 1]) - expect).abs() < 1e-12);
    // Partition {0,3} {1,2}: C1 = 0, so C_eff = 0.
    assert_eq!(c_eff(&m, &[0, 1, 1, 0]), 0.0);
    // Singletons: ((1/4!))^(1/4).
    assert!((c_eff(&m, &[0, 1, 2, 3]) - (1.0f64 / 24.0).powf(0.25)).abs() < 1e-12);
}

#[test]
fn enumeration_visits_bell_numbers_of_distinct_partitions() {
    let bell = [1usize, 2, 5, 15, 52, 203];
    for n in 1..=6 {
        let mut seen = std::collections::BTreeSet::new();
        for_each_partition(n, |l| {
            assert_eq!(l[0], 0);
            // canonical: each label at most 1 + max of the previous ones
            let mut mx = 0;
            for &x in &l[1..] {
                assert!(x <= mx + 1);
                mx = mx.max(x);
            }
            seen.insert(l.to_vec());
        });
        assert_eq!(seen.len(), bell[n - 1], "n = {n}");
    }
}

fn sample_grasp() -> ContactSet {
    set(vec![
        finger(
            "palm",
            vec![
                c([-0.03, 0.0, 0.05], [1.0, 0.0, 0.0]),
                c([-0.03, 0.01, 0.06], [1.0, 0.1, 0.0]),
            ],
        ),
        finger("thumb", vec![c([0.0, -0.03, 0.05], [0.0, 1.0, 0.0])]),
        finger(
            "index",
            vec![
                c([0.03, 0.01, 0.07], [-1.0, 0.0, 0.0]),
                c([0.02, 0.02, 0.07], [-0.7, -0.7, 0.0]),
            ],
        ),
        finger("middle", vec![c([0.03, 0.0, 0.05], [-1.0, 0.1, 0.0])]),
    ])
}

#[test]
fn result_is_invariant_to_finger_and_contact_order() {
    let a = decompose(&sample_grasp()).unwrap();
    let mut s = sample_grasp();
    s.fingers.reverse();
    for f in &mut s.fingers {
        f.contacts.reverse();
    }
    let b = decompose(&s).unwrap();
    assert_eq!(a.fingers, b.fingers);
    assert!((a.c_eff - b.c_eff).abs() < 1e-12);
    assert_eq!(a.vfs.len(), b.vfs.len());
    for (x, y) in a.vfs.iter().zip(&b.vfs) {
        assert_eq!(x.fingers, y.fingers);
        for k in 0..3 {
            assert!(
                (x.position[k] - y.position[k]).abs() < 1e-12
                    && (x.normal[k] - y.normal[k]).abs() < 1e-12
            );
        }
    }
}

fn rigid(s: &ContactSet, rot_z: f64, t: [f64; 3]) -> ContactSet {
    let (cs, sn) = (rot_z.cos(), rot_z.sin());
    let r = |v: [f64; 3]| [cs * v[0] - sn * v[1], sn * v[0] + cs * v[1], v[2]];
    let mut o = s.clone();
    for f in &mut o.fingers {
        for c in &mut f.contacts {
            let p = r(c.position);
            c.position = [p[0] + t[0], p[1] + t[1], p[2] + t[2]];
            c.normal = r(c.normal);
        }
    }
    o
}

#[test]
fn rigid_motion_of_both_grasps_leaves_errors_unchanged() {
    let robot = sample_grasp();
    let human = set(vec![
        finger("palm", vec![c([-0.035, 0.0, 0.05], [1.0, 0.0, 0.0])]),
        finger("index", vec![c([0.03, 0.0, 0.06], [-1.0, 0.0, 0.0])]),
    ]);
    let e1 = compare(&decompose(&robot).unwrap(), &decompose(&human).unwrap());
    let e2 = compare(
        &decompose(&rigid(&robot, 0.7, [0.1, -0.2, 0.3])).unwrap(),
        &decompose(&rigid(&human, 0.7, [0.1, -0.2, 0.3])).unwrap(),
    );
    assert!((e1.position_error_mm.unwrap() - e2.position_error_mm.unwrap()).abs() < 1e-9);
    assert!((e1.orientation_error_deg.unwrap() - e2.orientation_error_deg.unwrap()).abs() < 1e-6);
}

#[test]
fn unequal_vf_counts_give_lower_bound_and_name_the_unmatched() {
    // Human: palm vs fingers vs thumb pushing sideways (3 VFs). Robot: palm vs one finger (2).
    let human = set(vec![
        finger("palm", vec![c([-0.03, 0.0, 0.0], [1.0, 0.0, 0.0])]),
        finger("index", vec![c([0.03, 0.0, 0.0], [-1.0, 0.0, 0.0])]),
        finger("thumb", vec![c([0.0, 0.04, 0.0], [0.0, -1.0, 0.0])]),
    ]);
    let hd = decompose(&human).unwrap();
    assert_eq!(hd.vfs.len(), 3, "{hd}");
    let robot = set(vec![
        finger("palm", vec![c([-0.03, 0.0, 0.0], [1.0, 0.0, 0.0])]),
        finger("f1", vec![c([0.04, 0.0, 0.0], [-1.0, 0.0, 0.0])]),
    ]);
    let rd = decompose(&robot).unwrap();
    let cmp = compare(&rd, &hd);
    assert_eq!((cmp.robot_vfs, cmp.human_vfs), (2, 3));
    assert_eq!(cmp.unmatched_human, vec![vec!["thumb".to_string()]]);
    // palm-palm 0 mm, f1-index 10 mm -> mean 5 mm over the matched pairs only.
    assert!((cmp.position_error_mm.unwrap() - 5.0).abs() < 1e-9, "{cmp}");
    assert!(cmp.orientation_error_deg.unwrap().abs() < 1e-9);
}

#[test]
fn assignment_is_optimal() {
    let cost = vec![
        vec![4.0, 1.0, 3.0],
        vec![2.0, 0.0, 5.0],
        vec![3.0, 2.0, 2.0],
    ];
    let a = min_cost_assignment(&cost);
    let total: f64 = a.iter().map(|&(r, c)| cost[r][c]).sum();
    assert_eq!(total, 5.0); // 1 + 2 + 2
    let rect = vec![vec![5.0, 1.0], vec![1.0, 5.0], vec![0.5, 0.6]];
    let a = min_cost_assignment(&rect);
    assert_eq!(a.len(), 2);
    assert_eq!(a.iter().map(|&(r, c)| rect[r][c]).sum::<f64>(), 1.5); // (0,1)+(2,0)
}

#[test]
fn degenerate_inputs_are_defined_or_clear_errors() {
    let empty = decompose(&set(vec![])).unwrap();
    assert!(empty.vfs.is_empty() && empty.c_eff == 0.0);
    let one = decompose(&set(vec![finger(
        "palm",
        vec![c([0.0; 3], [0.0, 0.0, 1.0])],
    )]))
    .unwrap();
    assert_eq!(one.vfs.len(), 1);
    assert_eq!(one.c_eff, 1.0);
    // Zero-force contacts: the finger takes no part.
    let z = decompose(&set(vec![
        finger(
            "a",
            vec![Contact {
                position: [0.0; 3],
                normal: [1.0, 0.0, 0.0],
                force: Some(0.0),
            }],
        ),
        finger("b", vec![c([0.0; 3], [1.0, 0.0, 0.0])]),
    ]))
    .unwrap();
    assert_eq!(z.ignored, vec!["a"]);
    assert_eq!(z.vfs.len(), 1);
    let e = decompose(&set(vec![finger(
        "a",
        vec![c([f64::NAN, 0.0, 0.0], [1.0, 0.0, 0.0])],
    )]))
    .unwrap_err();
    assert!(e
        .to_string()
        .contains("finger 'a' contact 0: position is not finite"));
    let e = decompose(&set(vec![finger("a", vec![c([0.0; 3], [0.0, 0.0, 0.0])])])).unwrap_err();
    assert!(e.to_string().contains("zero length"));
    let e = decompose(&set(vec![finger("a", vec![]), finger("a", vec![])])).unwrap_err();
    assert!(e.to_string().contains("listed twice"));
    let seven: Vec<FingerContacts> = (0..7)
        .map(|i| finger(&format!("f{i}"), vec![c([0.0; 3], [1.0, 0.0, 0.0])]))
        .collect();
    assert!(matches!(
        decompose(&set(seven)),
        Err(VfError::TooManyFingers(7))
    ));
    let cmp = compare(&empty, &one);
    assert!(cmp.position_error_mm.is_none() && cmp.unmatched_human.len() == 1);
}

fn arb_contact() -> impl Strategy<Value = Contact> {
    (
        prop::array::uniform3(-0.1f64..0.1),
        prop::array::uniform3(-1.0f64..1.0),
        prop::option::of(0.0f64..20.0),
    )
        .prop_filter("non-zero normal", |(_, n, _)| {
            (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt() > 1e-3
        })
        .prop_map(|(p, n, f)| Contact {
            position: p,
            normal: n,
            force: f,
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]
    #[test]
    fn random_contact_sets_never_panic_and_stay_in_range(
        fingers in prop::collection::vec(prop::collection::vec(arb_contact(), 0..5), 0..7)
    ) {
        let s = set(fingers.into_iter().enumerate().map(|(i, cs)| finger(&format!("f{i}"), cs)).collect());
        let d = decompose(&s).unwrap();
        prop_assert!(d.c_eff >= 0.0 && d.c_eff <= 1.0 + 1e-12);
        let covered: usize = d.vfs.iter().map(|v| v.fingers.len()).sum();
        prop_assert_eq!(covered, d.fingers.len());
        for v in &d.vfs {
            prop_assert!(v.cohesion >= 0.0 && v.cohesion <= 1.0 + 1e-12);
            let n = (v.normal[0].powi(2) + v.normal[1].powi(2) + v.normal[2].powi(2)).sqrt();
            prop_assert!(n.abs() < 1e-9 || (n - 1.0).abs() < 1e-9);
        }
        // The best partition is at least as good as every other.
        let mut best_other: f64 = 0.0;
        for_each_partition(d.fingers.len(), |l| best_other = best_other.max(c_eff(&d.coupling, l)));
        prop_assert!(d.c_eff >= best_other - 1e-12);
        let cmp = compare(&d, &d);
        if let Some(e) = cmp.position_error_mm { prop_assert!(e.abs() < 1e-9); }
    }
}
