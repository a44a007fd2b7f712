//! Eye-head coordination against analytic expectations: the propensity rule's head share
//! (Stahl's linear law), the vestibulo-ocular reflex (eyes + head + body = gaze exactly
//! whenever nothing is at a limit), eyes leading the head, limits never exceeded under random
//! gaze, time-step independence of the exact follower, the out-of-reach policies, the
//! chain's shares and the soft clamp's shape.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use visual_roadmap::eye_head::{
    EyeHead, EyeHeadConfig, EyeHeadConfigError, EyeHeadPose, OutOfReach, soft_clamp,
};

const DT: f64 = 1.0 / 60.0;

/// A saccade-like gaze shift from `from` to `to` with main-sequence duration (21 ms + 2.2 ms
/// per degree) and a minimum-jerk profile, then `hold` seconds of fixation. Returns every
/// frame's pose.
fn shift(
    s: &mut EyeHead,
    cfg: &EyeHeadConfig,
    from: [f64; 2],
    to: [f64; 2],
    hold: f64,
    dt: f64,
) -> Vec<(f64, [f64; 2], EyeHeadPose)> {
    let amp = (to[0] - from[0]).hypot(to[1] - from[1]);
    let dur = 0.021 + 0.0022 * amp;
    let mut out = Vec::new();
    let mut t = 0.0;
    while t < dur + hold {
        t += dt;
        let u = (t / dur).min(1.0);
        let m = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
        let g = [
            from[0] + (to[0] - from[0]) * m,
            from[1] + (to[1] - from[1]) * m,
        ];
        out.push((t, g, s.step(cfg, g, None, dt)));
    }
    out
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

#[test]
fn small_shifts_are_made_by_the_eyes_alone() {
    let cfg = EyeHeadConfig::default();
    let mut s = EyeHead::new();
    let frames = shift(&mut s, &cfg, [0.0; 2], [10.0, 6.0], 2.0, DT);
    let last = frames.last().unwrap().2;
    assert!(
        last.head[0].abs() < 1e-9 && last.head[1].abs() < 1e-9,
        "{last:?}"
    );
    assert!(close(last.eyes[0].yaw, 10.0, 1e-9) && close(last.eyes[0].pitch, 6.0, 1e-9));
    assert!(!last.clamped);
}

#[test]
fn large_shifts_give_the_head_the_propensity_share() {
    let cfg = EyeHeadConfig::default();
    for amp in [20.0, 30.0, 40.0] {
        let mut s = EyeHead::new();
        let frames = shift(&mut s, &cfg, [0.0; 2], [amp, 0.0], 3.0, DT);
        let last = frames.last().unwrap().2;
        // Stahl's law: slope * (A - eye-only range); the eyes hold the rest.
        let want = cfg.yaw.slope * (amp - cfg.yaw.eye_only_deg);
        assert!(
            close(last.head[0], want, 0.05),
            "A {amp}: head {:?} want {want}",
            last.head
        );
        assert!(close(last.eyes[0].yaw, amp - want, 0.05), "{last:?}");
        assert!(close(last.gaze[0], amp, 1e-9));
    }
}

#[test]
fn a_shift_is_measured_from_where_the_head_was() {
    // Two 25-degree shifts in a row (comfort out of the way): the second one's head share is
    // again the law's share of its own amplitude, added to where the first left the head.
    let cfg = EyeHeadConfig {
        eye_comfort_deg: 60.0,
        ..EyeHeadConfig::default()
    };
    let share = cfg.yaw.slope * (25.0 - cfg.yaw.eye_only_deg);
    let mut s = EyeHead::new();
    shift(&mut s, &cfg, [0.0; 2], [25.0, 0.0], 2.0, DT);
    assert!(close(s.head_goal()[0], share, 1e-9), "{:?}", s.head_goal());
    let p = shift(&mut s, &cfg, [25.0, 0.0], [50.0, 0.0], 3.0, DT)
        .last()
        .unwrap()
        .2;
    assert!(close(p.head[0], 2.0 * share, 0.05), "{p:?}");
    // Back to straight ahead: the head comes back by the same share.
    let p = shift(&mut s, &cfg, [50.0, 0.0], [25.0, 0.0], 3.0, DT)
        .last()
        .unwrap()
        .2;
    assert!(close(p.head[0], share, 0.05), "{p:?}");
}

#[test]
fn the_eyes_do_not_rest_beyond_comfort() {
    // 30 then 30 more: the law alone would leave the eyes at 60 - 2 * 10.5 = 39 degrees; the
    // head is pulled along until they are within 25.
    let cfg = EyeHeadConfig::default();
    let mut s = EyeHead::new();
    shift(&mut s, &cfg, [0.0; 2], [30.0, 0.0], 2.0, DT);
    let p = shift(&mut s, &cfg, [30.0, 0.0], [60.0, 0.0], 3.0, DT)
        .last()
        .unwrap()
        .2;
    assert!(close(p.head[0], 60.0 - cfg.eye_comfort_deg, 0.05), "{p:?}");
    assert!(close(p.eyes[0].yaw, cfg.eye_comfort_deg, 0.05), "{p:?}");
}

#[test]
fn the_eyes_counter_rotate_while_the_head_catches_up() {
    let cfg = EyeHeadConfig::default();
    let mut s = EyeHead::new();
    let frames = shift(&mut s, &cfg, [0.0; 2], [40.0, -20.0], 2.0, DT);
    for (t, g, p) in &frames {
        // Vestibulo-ocular reflex: whatever the head does, the gaze is where it was asked.
        assert!(!p.clamped, "t {t}: {p:?}");
        for a in 0..2 {
            assert!(close(p.gaze[a], g[a], 1e-9), "t {t}: {p:?} vs {g:?}");
        }
        assert!(close(p.head[0] + p.eyes[0].yaw, g[0], 1e-9));
    }
    // Eyes lead: when the gaze arrives, the head has made less than half of its final turn.
    let dur = 0.021 + 0.0022 * 40f64.hypot(20.0);
    let at_arrival = frames.iter().find(|f| f.0 >= dur).unwrap().2;
    let final_head = frames.last().unwrap().2.head;
    assert!(final_head[0] > 10.0);
    assert!(
        at_arrival.head[0] < 0.5 * final_head[0],
        "{at_arrival:?} final {final_head:?}"
    );
    // The head then turns monotonically towards its goal and the eyes back (no overshoot).
    let after: Vec<_> = frames.iter().filter(|f| f.0 >= dur).collect();
    for w in after.windows(2) {
        assert!(w[1].2.head[0] >= w[0].2.head[0] - 1e-12);
        assert!(w[1].2.head[0] <= final_head[0] + 1e-6);
        assert!(w[1].2.eyes[0].yaw <= w[0].2.eyes[0].yaw + 1e-12);
    }
    // Lids follow the eyes' pitch (down: one to one by default).
    let last = frames.last().unwrap().2;
    assert!(close(
        last.lids[0],
        last.eyes[0].pitch * cfg.lid_down,
        1e-12
    ));
}

#[test]
fn limits_are_never_exceeded_under_random_gaze() {
    for policy in [OutOfReach::Clamp, OutOfReach::TurnBody, OutOfReach::Drop] {
        let cfg = EyeHeadConfig {
            out_of_reach: policy,
            ..EyeHeadConfig::default()
        };
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut s = EyeHead::new();
        let mut g = [0.0, 0.0];
        for _ in 0..200 {
            let to = [
                rng.random_range(-200.0..200.0),
                rng.random_range(-120.0..120.0),
            ];
            for (_, _, p) in shift(&mut s, &cfg, g, to, rng.random_range(0.0..1.0), DT) {
                let (e, h) = (&cfg.eyes, &cfg.head);
                assert!(
                    p.eyes[0].yaw >= -e.inner_deg && p.eyes[0].yaw <= e.outer_deg,
                    "{p:?}"
                );
                assert!(
                    p.eyes[1].yaw >= -e.outer_deg && p.eyes[1].yaw <= e.inner_deg,
                    "{p:?}"
                );
                assert!(p.eyes[0].pitch >= -e.down_deg && p.eyes[0].pitch <= e.up_deg);
                assert!(
                    p.head[0] >= -h.right_deg && p.head[0] <= h.left_deg,
                    "{p:?}"
                );
                assert!(p.head[1] >= -h.down_deg && p.head[1] <= h.up_deg, "{p:?}");
                if policy != OutOfReach::TurnBody {
                    assert_eq!(p.body_yaw, 0.0);
                }
                assert!(p.gaze.iter().all(|v| v.is_finite()));
            }
            g = to;
        }
    }
}

#[test]
fn the_follower_does_not_depend_on_the_frame_rate() {
    let cfg = EyeHeadConfig::default();
    let run = |dt: f64| {
        let mut s = EyeHead::new();
        // A step of the gaze (no shift profile): the head's path is the follower's alone.
        let mut out = Vec::new();
        let mut t = 0.0;
        while t < 1.0 - 1e-9 {
            t += dt;
            let p = s.step(&cfg, [30.0, 0.0], None, dt);
            out.push((t, p.head[0]));
        }
        out
    };
    let (fast, slow) = (run(1.0 / 240.0), run(1.0 / 30.0));
    for (t, h) in &slow {
        let f = fast
            .iter()
            .min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs()))
            .unwrap();
        // One frame of the slow run later the step is seen (the first frame's goal): allow
        // the head's motion in one 1/30 s frame.
        assert!(close(*h, f.1, 3.0), "t {t}: {h} vs {}", f.1);
    }
    // 95 % of the way in the settle time, measured from the first step.
    let goal = cfg.yaw.slope * (30.0 - cfg.yaw.eye_only_deg);
    let at = fast
        .iter()
        .find(|(t, _)| *t >= cfg.head_settle_s + 1.0 / 240.0)
        .unwrap();
    assert!(close(at.1 / goal, 0.95, 0.01), "{} of {goal}", at.1);
}

#[test]
fn out_of_reach_clamps_turns_the_body_or_drops() {
    let base = EyeHeadConfig::default();
    let (_, hi) = base.reach();
    let far = [hi[0] + 40.0, 0.0];
    assert!(!base.within_reach(far) && base.within_reach([hi[0] - 1.0, 0.0]));

    let mut s = EyeHead::new();
    let clamp = shift(&mut s, &base, [0.0; 2], far, 4.0, DT)
        .last()
        .unwrap()
        .2;
    assert!(clamp.clamped);
    assert!(
        close(clamp.gaze[0], hi[0], 0.5 + base.soft_zone_deg),
        "{clamp:?}"
    );
    assert_eq!(clamp.body_yaw, 0.0);

    let turn = EyeHeadConfig {
        out_of_reach: OutOfReach::TurnBody,
        ..base.clone()
    };
    let mut s = EyeHead::new();
    let p = shift(&mut s, &turn, [0.0; 2], far, 6.0, DT)
        .last()
        .unwrap()
        .2;
    // The body takes what eyes and head cannot make outside their soft zones.
    let want = far[0] - (hi[0] - 2.0 * turn.soft_zone_deg);
    assert!(close(p.body_yaw, want, 0.05), "{p:?} want body {want}");
    assert!(close(p.gaze[0], far[0], 1e-6), "{p:?}");

    let drop = EyeHeadConfig {
        out_of_reach: OutOfReach::Drop,
        ..base.clone()
    };
    let mut s = EyeHead::new();
    shift(&mut s, &drop, [0.0; 2], [20.0, 5.0], 2.0, DT);
    // A jump out of reach (a look-at far behind): the gaze stays where it was.
    let mut p = s.step(&drop, far, None, DT);
    for _ in 0..120 {
        p = s.step(&drop, far, None, DT);
    }
    assert!(p.clamped);
    assert!(
        close(p.gaze[0], 20.0, 1e-6) && close(p.gaze[1], 5.0, 1e-6),
        "{p:?}"
    );
}

#[test]
fn vergence_turns_both_eyes_inwards_and_keeps_the_cyclopean_gaze() {
    let cfg = EyeHeadConfig::default();
    let mut s = EyeHead::settled(&cfg, [0.0, 0.0]);
    let p = s.step(&cfg, [0.0, 0.0], Some(0.3), DT);
    let want = (cfg.interocular_m / 2.0).atan2(0.3).to_degrees();
    assert!(
        close(p.eyes[0].yaw, -want, 1e-9) && close(p.eyes[1].yaw, want, 1e-9),
        "{p:?}"
    );
    assert!(close(p.gaze[0], 0.0, 1e-9));
}

#[test]
fn the_chain_shares_the_head_by_weight() {
    let cfg = EyeHeadConfig::default();
    let head = [30.0, -10.0];
    let shares: Vec<_> = cfg.chain_angles(head).collect();
    let total: f64 = cfg.chain.iter().map(|l| l.weight).sum();
    for ((name, a), l) in shares.iter().zip(&cfg.chain) {
        assert_eq!(*name, l.name);
        assert!(close(a[0], head[0] * l.weight / total, 1e-12));
    }
    let sum = shares
        .iter()
        .fold([0.0, 0.0], |s, (_, a)| [s[0] + a[0], s[1] + a[1]]);
    assert!(close(sum[0], head[0], 1e-12) && close(sum[1], head[1], 1e-12));
}

#[test]
fn soft_clamp_is_smooth_monotone_and_bounded() {
    let (lo, hi, soft) = (-30.0, 50.0, 5.0);
    let mut prev = f64::NEG_INFINITY;
    let mut x = -200.0;
    while x <= 200.0 {
        let y = soft_clamp(x, lo, hi, soft);
        assert!(y >= lo && y <= hi, "{x} -> {y}");
        if (lo + 1.0..=hi - 1.0).contains(&x) {
            assert!(y > lo && y < hi);
        }
        assert!(y >= prev, "not monotone at {x}");
        if x >= lo + soft && x <= hi - soft {
            assert_eq!(y, x);
        }
        prev = y;
        x += 0.01;
    }
    // Slope continuous at the edge of the soft zone (tanh's slope is 1 at 0).
    let b = hi - soft;
    let d =
        |x: f64| (soft_clamp(x + 1e-6, lo, hi, soft) - soft_clamp(x - 1e-6, lo, hi, soft)) / 2e-6;
    assert!(close(d(b - 1e-4), d(b + 1e-4), 1e-3));
    assert_eq!(soft_clamp(100.0, lo, hi, 0.0), hi);
    assert_eq!(soft_clamp(f64::NAN, lo, hi, soft), lo);
}

#[test]
fn non_finite_input_and_time_hold_the_pose() {
    let cfg = EyeHeadConfig::default();
    let mut s = EyeHead::new();
    shift(&mut s, &cfg, [0.0; 2], [30.0, 10.0], 2.0, DT);
    let before = s.step(&cfg, [30.0, 10.0], None, DT);
    for bad in [[f64::NAN, 0.0], [f64::INFINITY, 1.0]] {
        let p = s.step(&cfg, bad, None, DT);
        assert!(close(p.gaze[0], before.gaze[0], 1e-6), "{p:?}");
    }
    let p = s.step(&cfg, [30.0, 10.0], None, f64::NAN);
    assert!(p.gaze.iter().all(|v| v.is_finite()));
}

#[test]
fn settings_parse_from_ron_and_refuse_out_of_range_values() {
    let cfg =
        EyeHeadConfig::from_ron("(yaw: (eye_only_deg: 20.0, slope: 0.5), out_of_reach: TurnBody)")
            .unwrap();
    assert_eq!(cfg.yaw.eye_only_deg, 20.0);
    assert_eq!(cfg.out_of_reach, OutOfReach::TurnBody);
    assert_eq!(cfg.head, EyeHeadConfig::default().head);
    match EyeHeadConfig::from_ron("(yaw: (eye_only_deg: 20.0, slope: 1.5))") {
        Err(EyeHeadConfigError::OutOfRange { field, .. }) => assert_eq!(field, "yaw.slope"),
        other => panic!("{other:?}"),
    }
    let e = EyeHeadConfig::from_ron("(eyez: ())").unwrap_err();
    assert!(
        matches!(e, EyeHeadConfigError::Parse(ref m) if m.contains("eyez")),
        "{e}"
    );
    let zero = EyeHeadConfig {
        chain: vec![],
        ..EyeHeadConfig::default()
    };
    assert_eq!(zero.validate(), Err(EyeHeadConfigError::EmptyChain));
    let nan = EyeHeadConfig {
        head_settle_s: f64::NAN,
        ..EyeHeadConfig::default()
    };
    assert!(
        matches!(nan.validate(), Err(EyeHeadConfigError::OutOfRange { ref field, .. }) if field == "head_settle_s")
    );
    assert_eq!(EyeHeadConfig::default().validate(), Ok(()));
}
