//! Planner and arm-model costs: one planner step (handle_input + drain) in the states that
//! matter, inverse and forward kinematics, and planning one capped trajectory.

use criterion::{black_box, criterion_group, criterion_main, BatchSize, Criterion};
use hrc_core::arm::{forward, inverse, ArmLimits, JointAngles, OperatorZone, ToolPose, Trajectory};
use hrc_core::planner::{
    ArmCommand, ArmStatus, Input, Output, Planner, PlannerConfig, PlannerEvent, StationLayout,
};
use hrc_core::pose::Pose;
use hrc_core::protocol::{Event, Reading};
use hrc_core::time::Millis;

/// Drain; returns the last move goal commanded (with its duration), whether a prompt was
/// shown, and the next deadline.
fn drain(p: &mut Planner) -> (Option<(JointAngles, u64)>, bool, u64) {
    let mut goal = None;
    let mut asking = false;
    loop {
        match p.poll_output() {
            Output::Timeout(t) => return (goal, asking, t.0),
            Output::Command(ArmCommand::MoveJoints {
                goal: g,
                duration_ms,
                ..
            }) => goal = Some((g, duration_ms)),
            Output::Event(PlannerEvent::Protocol {
                event: Event::Prompt(_),
                ..
            }) => asking = true,
            _ => {}
        }
    }
}

fn at(q: &JointAngles, moving: bool) -> ArmStatus {
    ArmStatus {
        present_ticks: q.to_ticks(),
        moving,
        ..ArmStatus::default()
    }
}

/// Drive a planner with an ideal arm (moves arrive after their duration, status on every
/// step) until it asks the operator. Returns the asking planner, a clone taken while the
/// second move was under way, that move's goal, and the time.
fn prepared() -> (Planner, Planner, JointAngles, u64) {
    let mut p = Planner::new(PlannerConfig::default(), StationLayout::default()).unwrap();
    let mut q = JointAngles([0.0, -1.2, 1.0, 0.2]);
    let mut now = 0u64;
    p.handle_input(Input::ServoStatus {
        now: Millis(now),
        status: at(&q, false),
    });
    drain(&mut p);
    p.handle_input(Input::Start { now: Millis(now) });
    let (mut pending, mut asking, mut deadline) = drain(&mut p);
    let mut second_move = None;
    let mut moves = 0;
    for _ in 0..1000 {
        if asking {
            break;
        }
        if let Some((goal, duration)) = pending.take() {
            moves += 1;
            // The second move (to the pick approach) is followed by another move (down to
            // the pick), so its arrival plans a trajectory.
            if moves == 2 {
                second_move = Some((p.clone(), goal));
            }
            now += duration;
            q = goal;
            p.handle_input(Input::ServoStatus {
                now: Millis(now),
                status: at(&q, false),
            });
        } else {
            now = now.max(deadline);
            p.handle_input(Input::ServoStatus {
                now: Millis(now),
                status: at(&q, false),
            });
            let (g, a, _) = drain(&mut p);
            pending = g;
            asking = a;
            if pending.is_some() || asking {
                continue;
            }
            p.handle_input(Input::Timeout { now: Millis(now) });
        }
        let (g, a, d) = drain(&mut p);
        pending = pending.or(g);
        asking |= a;
        deadline = d;
    }
    assert!(asking, "the ideal arm reaches the question");
    let (moving, goal) = second_move.expect("two moves were commanded");
    (p, moving, goal, now)
}

fn bench(c: &mut Criterion) {
    let (asking, moving, goal, now) = prepared();
    let t = Millis(now + 33);

    c.bench_function("planner step: reading while asking", |b| {
        b.iter_batched_ref(
            || asking.clone(),
            |p| {
                p.handle_input(Input::Reading {
                    now: t,
                    reading: Reading::Pose(Pose::RB),
                    confidence: 0.9,
                });
                black_box(drain(p))
            },
            BatchSize::SmallInput,
        )
    });
    c.bench_function("planner step: status while moving", |b| {
        let s = at(&JointAngles([0.0, -1.1, 0.9, 0.2]), true);
        b.iter_batched_ref(
            || moving.clone(),
            |p| {
                p.handle_input(Input::ServoStatus { now: t, status: s });
                black_box(drain(p))
            },
            BatchSize::SmallInput,
        )
    });
    c.bench_function("planner step: arrival, next move planned", |b| {
        let s = at(&goal, false);
        b.iter_batched_ref(
            || moving.clone(),
            |p| {
                p.handle_input(Input::ServoStatus { now: t, status: s });
                black_box(drain(p))
            },
            BatchSize::SmallInput,
        )
    });

    let limits = ArmLimits::default();
    let poses: Vec<ToolPose> = (0..128)
        .map(|i| {
            let a = (i as f32 / 128.0 - 0.5) * 4.0;
            ToolPose {
                x_mm: 12.0 + 180.0 * libm::cosf(a),
                y_mm: 180.0 * libm::sinf(a),
                z_mm: 40.0 + (i % 8) as f32 * 15.0,
                pitch_deg: 60.0 + (i % 4) as f32 * 10.0,
            }
        })
        .filter(|p| inverse(p, &limits).is_ok())
        .collect();
    assert!(poses.len() >= 64, "{} reachable", poses.len());
    c.bench_function("ik: inverse (per pose)", |b| {
        let mut i = 0;
        b.iter(|| {
            i = (i + 1) % poses.len();
            black_box(inverse(black_box(&poses[i]), &limits))
        })
    });
    let q = JointAngles([0.3, -0.4, 0.6, 0.9]);
    c.bench_function("fk: forward", |b| {
        b.iter(|| black_box(forward(black_box(&q))))
    });
    let zone = OperatorZone::default();
    let home = JointAngles([0.0, -1.0, 0.7, 0.3]);
    let present = inverse(
        &ToolPose {
            x_mm: 260.0,
            y_mm: 0.0,
            z_mm: 200.0,
            pitch_deg: 0.0,
        },
        &limits,
    )
    .unwrap();
    c.bench_function("trajectory: plan home → present (capped)", |b| {
        b.iter(|| black_box(Trajectory::plan(black_box(&home), &present, &limits, &zone)))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
