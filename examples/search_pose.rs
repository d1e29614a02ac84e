// Grid search for scene/mapping placement data (development aid, not part of the harness).
// (human palm placements: examples/tune_human.rs)
// robot:  search_pose robot HAND SCENE       -> grasp centre (x, y, delta) of the hand's mapping entry
// env: STEPS / XSTEPS / ZSTEPS comma-separated offsets (m) of y / x / delta; ENSEMBLE=N adds
// N-1 runs at dt with the believed pose jittered (0.5 mm, 0.5 deg) to the dt and dt/2 runs.
use graspmap::execute::{run_trial, ControllerParams, TrialSpec};
use graspmap::model::{HandModel, Scene};
use graspmap::sim::SimParams;
use std::path::Path;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let sim = SimParams::default();
    let steps: Vec<f32> = std::env::var("STEPS")
        .unwrap_or("-0.02,-0.01,0,0.01,0.02".into())
        .split(',')
        .map(|s| s.parse().unwrap())
        .collect();
    let zsteps: Vec<f32> = std::env::var("ZSTEPS")
        .unwrap_or("-0.01,0,0.01".into())
        .split(',')
        .map(|s| s.parse().unwrap())
        .collect();
    let xsteps: Vec<f32> = std::env::var("XSTEPS")
        .map(|v| v.split(',').map(|s| s.parse().unwrap()).collect())
        .unwrap_or_else(|_| steps.clone());
    let ensemble: usize = std::env::var("ENSEMBLE").map_or(1, |v| v.parse().unwrap());
    let jitter = graspmap::sweep::spec::RepeatJitter {
        position_m: 0.0005,
        yaw_deg: 0.5,
    };
    let none = graspmap::execute::ObjectError::NONE;
    let mut runs = vec![(1.0f32, none), (2.0, none)];
    runs.extend((1..ensemble).map(|k| (1.0, jitter.apply(none, 2008, &k.to_string()))));
    let mut results = vec![];
    {
        assert_eq!(a[1], "robot", "usage: search_pose robot HAND SCENE");
        let mut hand = HandModel::load(&Path::new("hands").join(&a[2])).unwrap();
        let human = HandModel::load(Path::new("hands/human")).unwrap();
        let sc = Scene::load(Path::new(&format!("scenes/{}.json", a[3]))).unwrap();
        let hc = graspmap::execute::trial::human_grasp_centre(Some(&human), sc.grasp);
        let base = hand.mapping[&sc.grasp].grasp_centre_m;
        let volar = hand.mapping[&sc.grasp].volar;
        for &x in &xsteps {
            for &y in &steps {
                for &z in &zsteps {
                    let e = hand.mapping.get_mut(&sc.grasp).unwrap();
                    e.grasp_centre_m = [base[0] + x, base[1] + y, base[2] + z];
                    // Scored at the default timestep and at half of it: a placement counts
                    // only if its outcome survives halving dt. ENSEMBLE=N adds N−1 runs whose
                    // believed pose is jittered (0.5 mm, 0.5°, as sweeps/ensemble.json): a
                    // placement on a knife edge shows it.
                    let mut score = 0;
                    let mut fingers = Vec::new();
                    let mut worst_shove = 0.0f32;
                    let mut detail = String::new();
                    for &(div, err) in &runs {
                        let spec = TrialSpec::single(&hand.name, &sc.name, err, 0, true);
                        let sim = SimParams {
                            dt: sim.dt / div,
                            ..sim
                        };
                        let Ok(t) =
                            run_trial(&hand, &sc, &spec, hc, &sim, &ControllerParams::default())
                        else {
                            continue;
                        };
                        if t.physics.start_penetration_m > 0.0005 {
                            score -= 100;
                            continue;
                        }
                        let f = t.fingers_in_contact();
                        let held = t.hold.as_ref().map(|h| h.held).unwrap_or(false);
                        let shove = t.physics.object_displacement_close_m;
                        worst_shove = worst_shove.max(shove);
                        // Nothing may sink more than 2 mm into anything (issue «Physically
                        // faithful grasps»): a finger through a thin disc is no grasp.
                        let deep = t.physics.max_penetration_m.values().any(|&d| d > 0.002);
                        let pen: Vec<String> = t
                            .physics
                            .max_penetration_m
                            .iter()
                            .map(|(b, d)| format!("{b} {:.1}", d * 1e3))
                            .collect();
                        let fix = t
                            .physics
                            .peak_contact_force_n
                            .iter()
                            .filter(|(b, _)| b.as_str() != "object")
                            .fold(0.0f32, |a, (_, &f)| a.max(f));
                        if ensemble > 1 {
                            // Compact: H(eld)/d(ropped), shove mm, fingers when they differ.
                            detail += &format!(
                                " {}{:.1}{}",
                                if held { "H" } else { "d" },
                                shove * 1e3,
                                if !fingers.is_empty() && fingers != f {
                                    "*"
                                } else {
                                    ""
                                }
                            );
                        } else {
                            detail += &format!(
                                " | dt/{div}: {} pen [{}] mm shove {:.1} mm fixture {:.0} N",
                                if held { "held" } else { "NOT held" },
                                pen.join(", "),
                                shove * 1e3,
                                fix
                            );
                        }
                        score -= deep as i32 * 3;
                        // No hand–fixture force above the arm's limit (same issue).
                        score -= (fix > sim.arm_force_limit_n) as i32 * 3;
                        // A volar grasp ends on the palm (SPEC §1): no palm, no credit for it.
                        let palm = volar && f.iter().any(|x| x == "palm");
                        score += f.len() as i32 + if held { 4 } else { 0 } + palm as i32 * 3
                            - (shove > 0.01) as i32 * 2;
                        if fingers.is_empty() {
                            fingers = f;
                        } else if fingers != f {
                            score -= 3;
                        }
                    }
                    results.push((
                        score,
                        base[0] + x,
                        base[1] + y,
                        base[2] + z,
                        fingers,
                        worst_shove,
                        detail,
                    ));
                }
            }
        }
    }
    results.sort_by_key(|r| std::cmp::Reverse(r.0));
    for r in results.iter().take(12) {
        println!(
            "score {:3}  offset [{:.3}, {:.3}, {:.3}]  fingers {:?}  shove {:.1} mm{}",
            r.0,
            r.1,
            r.2,
            r.3,
            r.4,
            r.5 * 1e3,
            r.6
        );
    }
}
