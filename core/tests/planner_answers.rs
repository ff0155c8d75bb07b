//! The embedded two-pose protocol inside the cycle: timeouts → unresolved tray, fist cancel,
//! wrong kind, and the durable-log handshake.

mod planner_harness;

use hrc_core::arm::ToolPose;
use hrc_core::planner::{
    Fault, Input, Mode, Outcome, PlannerConfig, PlannerEvent, StationLayout, Target,
};
use hrc_core::pose::{Pose, PoseKind};
use hrc_core::protocol::{prompt_text, Event, Phase};
use hrc_core::time::Millis;
use planner_harness::{Answer, Sim};

fn near(a: &ToolPose, b: &ToolPose, mm: f32) -> bool {
    (a.x_mm - b.x_mm).abs() < mm && (a.y_mm - b.y_mm).abs() < mm && (a.z_mm - b.z_mm).abs() < mm
}

fn protocol_events(sim: &Sim) -> Vec<Event> {
    sim.events
        .iter()
        .filter_map(|(_, e)| match e {
            PlannerEvent::Protocol { event, .. } => Some(event.clone()),
            _ => None,
        })
        .collect()
}

#[test]
fn silent_operator_is_reprompted_then_unresolved() {
    let mut sim = Sim::new([Answer::Silent]);
    sim.cycle(300_000);
    assert_eq!(sim.planner.mode(), Mode::Ready);
    let ev = protocol_events(&sim);
    let timed_out: Vec<_> = ev
        .iter()
        .filter(|e| matches!(e, Event::TimedOut { .. }))
        .collect();
    assert_eq!(timed_out.len(), 2); // max_reprompts
    assert!(ev.contains(&Event::Unresolved {
        phase: Phase::Rank,
        rank: None
    }));
    assert_eq!(
        sim.count(|e| matches!(e, PlannerEvent::ResultConfirmed { .. })),
        0
    );
    assert!(sim.disk.is_empty());
    let layout = StationLayout::default();
    assert!(near(&sim.arm.releases[0].at, &layout.unresolved, 2.0));
    assert!(sim.events.iter().any(|(_, e)| *e
        == PlannerEvent::CycleDone {
            cycle: 1,
            outcome: Outcome::Unresolved
        }));
    assert!(sim.events.iter().any(|(_, e)| matches!(
        e,
        PlannerEvent::Moving {
            target: Target::Unresolved,
            ..
        }
    )));
    // The time between prompts is the configured phase timeout.
    let prompts: Vec<u64> = sim
        .events
        .iter()
        .filter(|(_, e)| {
            matches!(
                e,
                PlannerEvent::Protocol {
                    event: Event::Prompt(_),
                    ..
                }
            )
        })
        .map(|(t, _)| *t)
        .collect();
    assert_eq!(prompts.len(), 3);
    assert_eq!(prompts[1] - prompts[0], 15_000);
    assert_eq!(prompts[2] - prompts[1], 15_000);
    sim.check_invariants();
}

#[test]
fn material_timeout_files_nothing() {
    let mut sim = Sim::new([Answer::RankOnly(Pose::RD)]);
    sim.cycle(300_000);
    let ev = protocol_events(&sim);
    assert!(ev.contains(&Event::Accepted {
        phase: Phase::Rank,
        pose: Pose::RD
    }));
    assert!(ev.contains(&Event::Unresolved {
        phase: Phase::Material,
        rank: Some(Pose::RD)
    }));
    assert_eq!(
        sim.count(|e| matches!(e, PlannerEvent::ResultConfirmed { .. })),
        0
    );
    assert!(near(
        &sim.arm.releases[0].at,
        &StationLayout::default().unresolved,
        2.0
    ));
    sim.check_invariants();
}

#[test]
fn fist_cancels_and_the_new_answer_counts() {
    let mut sim = Sim::new([Answer::CancelThenGive {
        first_rank: Pose::RA,
        rank: Pose::RC,
        material: Pose::M6,
    }]);
    sim.cycle(300_000);
    let ev = protocol_events(&sim);
    assert!(ev.contains(&Event::Cancelled {
        phase: Phase::Material
    }));
    let confirmed: Vec<_> = sim
        .events
        .iter()
        .filter_map(|(_, e)| match e {
            PlannerEvent::ResultConfirmed { rank, material, .. } => Some((*rank, *material)),
            _ => None,
        })
        .collect();
    assert_eq!(confirmed, [(Pose::RC, Pose::M6)]);
    let place = StationLayout::default().place(Pose::RC, Pose::M6).unwrap();
    assert!(near(&sim.arm.releases[0].at, &place, 2.0));
    sim.check_invariants();
}

#[test]
fn wrong_kind_is_prompted_not_guessed() {
    let mut sim = Sim::new([Answer::WrongKindFirst(Pose::RE, Pose::M3)]);
    sim.cycle(300_000);
    let ev = protocol_events(&sim);
    let wrong = Event::WrongKind {
        expected: PoseKind::Rank,
        got: Pose::M3,
    };
    assert!(ev.contains(&wrong));
    assert_eq!(
        prompt_text(&wrong),
        "3 is a material pose; please show a rank (RA–RE)."
    );
    // The material shown during phase 1 was never accepted as anything.
    assert_eq!(
        ev.iter()
            .filter(|e| matches!(e, Event::Accepted { .. }))
            .collect::<Vec<_>>(),
        [
            &Event::Accepted {
                phase: Phase::Rank,
                pose: Pose::RE
            },
            &Event::Accepted {
                phase: Phase::Material,
                pose: Pose::M3
            }
        ]
    );
    assert_eq!(sim.disk.len(), 1);
    sim.check_invariants();
}

#[test]
fn placing_waits_for_the_log_and_faults_without_it() {
    let mut sim = Sim::new([Answer::Give(Pose::RA, Pose::M5)]);
    sim.auto_log = false;
    sim.input(Input::Start { now: Millis(0) });
    sim.run_until(300_000, |s| {
        s.count(|e| matches!(e, PlannerEvent::ResultConfirmed { .. })) == 1
    });
    let confirmed_at = sim.now;
    let moves_then = sim.arm.moves;
    // Not logged: the arm stays at the presentation pose …
    sim.run_until(confirmed_at + 4_900, |_| false);
    assert_eq!(sim.arm.moves, moves_then);
    assert_eq!(sim.planner.mode(), Mode::Running);
    // … a wrong cycle number is not an acknowledgement …
    sim.input(Input::ResultLogged {
        now: Millis(sim.now),
        cycle: 7,
    });
    assert_eq!(sim.arm.moves, moves_then);
    // … and after the log timeout the station stops safely, placing nothing.
    sim.run_until(confirmed_at + 6_000, |_| false);
    assert_eq!(sim.planner.mode(), Mode::Faulted);
    assert!(sim.events.iter().any(|(_, e)| *e
        == PlannerEvent::Fault {
            cycle: 1,
            fault: Fault::LogNotConfirmed { cycle: 1 }
        }));
    assert!(sim.arm.releases.is_empty());
    sim.check_invariants();

    // With the acknowledgement in time the cycle completes.
    let mut sim = Sim::new([Answer::Give(Pose::RA, Pose::M5)]);
    sim.auto_log = false;
    sim.input(Input::Start { now: Millis(0) });
    sim.run_until(300_000, |s| {
        s.count(|e| matches!(e, PlannerEvent::ResultConfirmed { .. })) == 1
    });
    sim.run_until(sim.now + 1_000, |_| false);
    sim.input(Input::ResultLogged {
        now: Millis(sim.now),
        cycle: 1,
    });
    sim.run_until(sim.now + 60_000, |s| s.planner.mode() == Mode::Ready);
    assert_eq!(sim.planner.mode(), Mode::Ready);
    assert_eq!(sim.arm.releases.len(), 1);
}

#[test]
fn readings_before_the_question_do_not_count() {
    // The operator shows RA from the start, while the arm is still picking: the hold only
    // starts counting at the prompt, so RA is accepted a full hold time after it.
    let mut sim = Sim::new([Answer::Silent]);
    sim.input(Input::Start { now: Millis(0) });
    sim.operator.showing = hrc_core::protocol::Reading::Pose(Pose::RA);
    sim.run_until(60_000, |s| {
        s.count(|e| {
            matches!(
                e,
                PlannerEvent::Protocol {
                    event: Event::Accepted { .. },
                    ..
                }
            )
        }) > 0
    });
    let time_of = |f: &dyn Fn(&Event) -> bool| {
        sim.events
            .iter()
            .find_map(|(t, e)| match e {
                PlannerEvent::Protocol { event, .. } if f(event) => Some(*t),
                _ => None,
            })
            .unwrap()
    };
    let prompt = time_of(&|e| matches!(e, Event::Prompt(_)));
    let accepted = time_of(&|e| matches!(e, Event::Accepted { .. }));
    assert!(prompt > 3_000, "the pick takes seconds: {prompt}");
    let hold = PlannerConfig::default().protocol.hold_ms;
    assert!(accepted >= prompt + hold, "{prompt} {accepted}");
}
