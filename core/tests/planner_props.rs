//! Property tests of the planner's safety contract: whatever the input sequence, no command
//! leaves the joint limits or the servo value ranges, and no ResultConfirmed occurs without
//! both poses accepted (in that cycle, after any cancel), at most once per cycle.

mod planner_harness;

use hrc_core::arm::{ArmLimits, GRIPPER_MAX_MM, GRIPPER_MIN_MM};
use hrc_core::planner::{
    ArmCommand, ArmStatus, Input, Output, Planner, PlannerConfig, PlannerEvent, StationLayout,
};
use hrc_core::pose::Pose;
use hrc_core::protocol::Reading;
use hrc_core::time::Millis;
use planner_harness::{check_result_invariants, Answer, Sim};
use proptest::prelude::*;

fn reading() -> impl Strategy<Value = Reading> {
    prop_oneof![
        2 => Just(Reading::NoHand),
        1 => Just(Reading::Fist),
        4 => (0usize..14).prop_map(|i| Reading::Pose(Pose::ALL[i])),
    ]
}

fn status() -> impl Strategy<Value = ArmStatus> {
    let ticks = prop_oneof![
        8 => 0i32..4096,
        1 => any::<i32>(),
    ];
    (
        proptest::array::uniform4(ticks),
        0i32..4096,
        any::<bool>(),
        prop_oneof![15 => Just([0u8; 5]), 1 => proptest::array::uniform5(any::<u8>())],
        prop_oneof![15 => Just(false), 1 => Just(true)],
    )
        .prop_map(
            |(present_ticks, gripper_ticks, moving, hardware_error, alert)| ArmStatus {
                present_ticks,
                gripper_ticks,
                moving,
                hardware_error,
                alert,
            },
        )
}

/// An input without its time (the driver adds increasing times).
#[derive(Debug, Clone)]
enum Step {
    Start,
    Reading(Reading, f32),
    Status(ArmStatus),
    Logged(u32),
    BusLost,
    EStop,
    Timeout,
    Reset,
    Stop,
}

fn step() -> impl Strategy<Value = Step> {
    prop_oneof![
        3 => Just(Step::Start),
        10 => (reading(), 0.0f32..1.0).prop_map(|(r, c)| Step::Reading(r, c)),
        10 => status().prop_map(Step::Status),
        2 => (0u32..4).prop_map(Step::Logged),
        1 => Just(Step::BusLost),
        1 => Just(Step::EStop),
        10 => Just(Step::Timeout),
        2 => Just(Step::Reset),
        1 => Just(Step::Stop),
    ]
}

fn check_command(c: &ArmCommand, limits: &ArmLimits) -> Result<(), TestCaseError> {
    match c {
        ArmCommand::MoveJoints {
            goal,
            profile_velocity,
            profile_acceleration,
            duration_ms,
        } => {
            prop_assert!(limits.check(goal).is_ok(), "goal {:?}", goal);
            prop_assert!(goal.to_ticks().iter().all(|t| (0..4096).contains(t)));
            // Never 0 (= unlimited on the servo), never beyond the register range.
            for v in profile_velocity.iter().chain(profile_acceleration.iter()) {
                prop_assert!((1..=32_767).contains(v));
            }
            prop_assert!(*duration_ms >= 2);
        }
        ArmCommand::Gripper { opening_mm, ticks } => {
            prop_assert!((GRIPPER_MIN_MM..=GRIPPER_MAX_MM).contains(opening_mm));
            prop_assert!((1481..=3126).contains(ticks));
        }
        _ => {}
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Arbitrary inputs straight into the planner (no arm model): it never panics, never
    /// commands outside the limits, and never confirms a result without accepted poses.
    #[test]
    fn no_input_sequence_breaks_the_contract(
        steps in proptest::collection::vec((step(), 0u64..700), 0..600)
    ) {
        let cfg = PlannerConfig::default();
        let limits = cfg.limits.clone();
        let mut p = Planner::new(cfg, StationLayout::default()).unwrap();
        let mut t = 0u64;
        let mut deadline = u64::MAX;
        let mut events = Vec::new();
        for (s, dt) in steps {
            t += dt;
            let now = Millis(t);
            let input = match s {
                Step::Start => Input::Start { now },
                Step::Reading(reading, confidence) => Input::Reading { now, reading, confidence },
                Step::Status(status) => Input::ServoStatus { now, status },
                Step::Logged(cycle) => Input::ResultLogged { now, cycle },
                Step::BusLost => Input::BusLost { now },
                Step::EStop => Input::EStop { now },
                // Either the due deadline or an early, spurious timeout.
                Step::Timeout => Input::Timeout { now: Millis(t.max(deadline.min(t + 1000))) },
                Step::Reset => Input::Reset { now },
                Step::Stop => Input::Stop { now },
            };
            p.handle_input(input);
            for _ in 0..1000 {
                match p.poll_output() {
                    Output::Timeout(d) => { deadline = d.0; break; }
                    Output::Command(c) => check_command(&c, &limits)?,
                    Output::Event(e) => events.push(e),
                    _ => {}
                }
            }
        }
        check_result_invariants(events.iter());
    }
}

fn answer() -> impl Strategy<Value = Answer> {
    let rank = (0usize..5).prop_map(|i| Pose::ALL[i]);
    let material = (5usize..14).prop_map(|i| Pose::ALL[i]);
    prop_oneof![
        6 => (rank.clone(), material.clone()).prop_map(|(r, m)| Answer::Give(r, m)),
        1 => Just(Answer::Silent),
        1 => rank.clone().prop_map(Answer::RankOnly),
        1 => (rank.clone(), material.clone()).prop_map(|(r, m)| Answer::WrongKindFirst(r, m)),
        1 => (rank.clone(), rank, material)
            .prop_map(|(a, r, m)| Answer::CancelThenGive { first_rank: a, rank: r, material: m }),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// Whole cycles with the fake arm, an operator giving random answers through a noisy
    /// recogniser, and at most one random fault: the invariants hold over the whole trace,
    /// and without a fault every cycle ends (filed or unresolved) with the arm home.
    #[test]
    fn random_cycles_with_noise_and_faults(
        answers in proptest::collection::vec(answer(), 1..4),
        noise in proptest::collection::vec(
            prop_oneof![12 => Just(None), 1 => reading().prop_map(Some)], 0..3000),
        fault in proptest::option::of((0u8..3, 0u64..150_000)),
    ) {
        let n = answers.len();
        let mut sim = Sim::new(answers);
        sim.noise = noise.into();
        if let Some((kind, at)) = fault {
            match kind {
                0 => sim.inject.push_back((at, Input::EStop { now: Millis(at) })),
                1 => sim.inject.push_back((at, Input::BusLost { now: Millis(at) })),
                _ => sim.alert_at = Some(at),
            }
        }
        for _ in 0..n {
            sim.cycle(200_000);
            if sim.planner.mode() != hrc_core::planner::Mode::Ready {
                break;
            }
        }
        sim.check_invariants();
        let limits = sim.planner.config().limits.clone();
        for c in sim.commands() {
            check_command(c, &limits)?;
        }
        prop_assert!(sim.arm.limit_violations.is_empty());
        prop_assert!(sim.arm.max_zone_speed <= 250.0, "{}", sim.arm.max_zone_speed);
        let faulted = sim.count(|e| matches!(e, PlannerEvent::Fault { .. })) > 0;
        let done = sim.count(|e| matches!(e, PlannerEvent::CycleDone { .. }));
        if !faulted {
            prop_assert_eq!(done, n);
        }
        // Every filed result went to disk first.
        prop_assert_eq!(
            sim.disk.len(),
            sim.count(|e| matches!(e, PlannerEvent::ResultConfirmed { .. }))
        );
    }
}
