//! E-stop, lost bus, servo alert and a jammed joint at every stage of a cycle: the arm is
//! stopped in place (HoldPosition), a Fault event names the cause, nothing unconfirmed is
//! filed, nothing moves afterwards, and Reset + Start recovers.

mod planner_harness;

use hrc_core::planner::{ArmCommand, Fault, Input, Mode, Output, PlannerEvent, Target};
use hrc_core::pose::Pose;
use hrc_core::protocol::Event;
use hrc_core::time::Millis;
use planner_harness::{Answer, Rec, Sim};

#[derive(Debug, Clone, Copy)]
enum Kind {
    EStop,
    BusLost,
    Alert,
}

/// Times (ms) inside each stage of the reference cycle (RB-2).
fn stage_times() -> Vec<(&'static str, u64)> {
    let mut sim = Sim::new([Answer::Give(Pose::RB, Pose::M2)]);
    sim.cycle(120_000);
    assert_eq!(sim.planner.mode(), Mode::Ready);
    let at = |f: &dyn Fn(&PlannerEvent) -> bool| {
        sim.events
            .iter()
            .find(|(_, e)| f(e))
            .map(|(t, _)| *t)
            .unwrap()
    };
    let moving = |want: Target| {
        at(&move |e| matches!(e, PlannerEvent::Moving { target, .. } if *target == want))
    };
    let place = Target::Place {
        rank: Pose::RB,
        material: Pose::M2,
    };
    vec![
        ("homing", moving(Target::Home) + 100),
        ("descending to pick", moving(Target::Pick) + 200),
        ("presenting (in zone)", moving(Target::Present) + 500),
        (
            "asking",
            at(&|e| {
                matches!(
                    e,
                    PlannerEvent::Protocol {
                        event: Event::Prompt(_),
                        ..
                    }
                )
            }) + 500,
        ),
        (
            "holding phase 2",
            at(&|e| {
                matches!(
                    e,
                    PlannerEvent::Protocol {
                        event: Event::Prompt(hrc_core::protocol::PromptKind::ShowMaterial),
                        ..
                    }
                )
            }) + 700,
        ),
        ("placing", moving(place) + 200),
    ]
}

fn run_with_fault(kind: Kind, at: u64) -> Sim {
    let mut sim = Sim::new([Answer::Give(Pose::RB, Pose::M2)]);
    match kind {
        Kind::EStop => sim.inject.push_back((at, Input::EStop { now: Millis(at) })),
        Kind::BusLost => sim
            .inject
            .push_back((at, Input::BusLost { now: Millis(at) })),
        Kind::Alert => sim.alert_at = Some(at),
    }
    sim.cycle(120_000);
    sim
}

fn assert_safe_stop(sim: &Sim, kind: Kind, stage: &str) {
    assert_eq!(sim.planner.mode(), Mode::Faulted, "{kind:?} {stage}");
    let fault_pos = sim
        .trace
        .iter()
        .position(|r| matches!(r, Rec::Out(Output::Event(PlannerEvent::Fault { .. }))))
        .unwrap();
    // HoldPosition right before the Fault event.
    assert_eq!(
        sim.trace[fault_pos - 1],
        Rec::Out(Output::Command(ArmCommand::HoldPosition)),
        "{kind:?} {stage}"
    );
    let fault = match &sim.trace[fault_pos] {
        Rec::Out(Output::Event(PlannerEvent::Fault { fault, .. })) => fault.clone(),
        _ => unreachable!(),
    };
    match kind {
        Kind::EStop => assert_eq!(fault, Fault::EStop),
        Kind::BusLost => assert_eq!(fault, Fault::BusLost),
        Kind::Alert => assert_eq!(
            fault,
            Fault::ServoAlert {
                hardware_error: [0, 0x20, 0, 0, 0],
                alert: true
            }
        ),
    }
    // Nothing commanded after the stop, and exactly one fault event.
    assert!(sim.trace[fault_pos..]
        .iter()
        .all(|r| !matches!(r, Rec::Out(Output::Command(c)) if *c != ArmCommand::HoldPosition)));
    assert_eq!(sim.count(|e| matches!(e, PlannerEvent::Fault { .. })), 1);
    // Nothing placed in a tray, and nothing filed that was not confirmed before the fault.
    assert!(sim.arm.releases.is_empty(), "{kind:?} {stage}");
    assert_eq!(
        sim.count(|e| matches!(e, PlannerEvent::CycleDone { .. })),
        0
    );
    sim.check_invariants();
}

#[test]
fn every_fault_at_every_stage_stops_safely() {
    let stages = stage_times();
    for (stage, at) in &stages {
        for kind in [Kind::EStop, Kind::BusLost, Kind::Alert] {
            let sim = run_with_fault(kind, *at);
            assert_safe_stop(&sim, kind, stage);
            let confirmed = sim.count(|e| matches!(e, PlannerEvent::ResultConfirmed { .. }));
            match *stage {
                "placing" => assert_eq!(confirmed, 1), // confirmed and logged before the fault
                _ => assert_eq!(confirmed, 0, "{kind:?} {stage}"),
            }
        }
    }
}

#[test]
fn fault_while_the_log_is_written_places_nothing() {
    let mut sim = Sim::new([Answer::Give(Pose::RD, Pose::M8)]);
    sim.auto_log = false;
    sim.input(Input::Start { now: Millis(0) });
    sim.run_until(120_000, |s| {
        s.count(|e| matches!(e, PlannerEvent::ResultConfirmed { .. })) == 1
    });
    sim.input(Input::EStop {
        now: Millis(sim.now + 10),
    });
    // A late acknowledgement does not restart motion.
    sim.input(Input::ResultLogged {
        now: Millis(sim.now + 20),
        cycle: 1,
    });
    sim.run_until(sim.now + 30_000, |_| false);
    assert_safe_stop(&sim, Kind::EStop, "awaiting log");
}

#[test]
fn jammed_joint_times_out() {
    let mut sim = Sim::new([Answer::Give(Pose::RA, Pose::M1)]);
    sim.arm.stall = true;
    sim.cycle(60_000);
    assert_eq!(sim.planner.mode(), Mode::Faulted);
    assert!(sim.events.iter().any(|(_, e)| matches!(
        e,
        PlannerEvent::Fault {
            fault: Fault::MotionTimeout {
                target: Target::Home
            },
            ..
        }
    )));
    sim.check_invariants();
}

#[test]
fn reset_and_start_recover() {
    let stages = stage_times();
    let (_, at) = stages[3]; // asking
    let mut sim = run_with_fault(Kind::Alert, at);
    assert_eq!(sim.planner.mode(), Mode::Faulted);
    // Further faults and starts are ignored while faulted.
    sim.input(Input::EStop {
        now: Millis(sim.now),
    });
    sim.input(Input::Start {
        now: Millis(sim.now),
    });
    assert_eq!(sim.planner.mode(), Mode::Faulted);
    // The shell reboots the servo, then resets the planner.
    sim.arm.hardware_error = [0; 5];
    sim.input(Input::Reset {
        now: Millis(sim.now),
    });
    assert_eq!(sim.planner.mode(), Mode::Idle);
    sim.operator
        .answers
        .push_back(Answer::Give(Pose::RE, Pose::M4));
    sim.cycle(120_000);
    assert_eq!(sim.planner.mode(), Mode::Ready);
    assert_eq!(sim.planner.cycle(), 2);
    assert_eq!(sim.disk.len(), 1);
    // The recovery cycle re-enabled torque and homed first.
    let after_reset = sim
        .trace
        .iter()
        .position(|r| matches!(r, Rec::Out(Output::Event(PlannerEvent::Reset))))
        .unwrap();
    let cmds: Vec<_> = sim.trace[after_reset..]
        .iter()
        .filter_map(|r| match r {
            Rec::Out(Output::Command(c)) => Some(c),
            _ => None,
        })
        .collect();
    assert_eq!(cmds[0], &ArmCommand::TorqueOn);
}

#[test]
fn stop_parks_or_holds() {
    // From ready: torque off (parked at home).
    let mut sim = Sim::new([Answer::Give(Pose::RA, Pose::M1)]);
    sim.cycle(120_000);
    sim.input(Input::Stop {
        now: Millis(sim.now),
    });
    assert_eq!(sim.commands().last(), Some(&ArmCommand::TorqueOff));
    assert_eq!(sim.planner.mode(), Mode::Stopped);
    // Mid-cycle: hold, keep torque.
    let mut sim = Sim::new([Answer::Give(Pose::RA, Pose::M1)]);
    sim.input(Input::Start { now: Millis(0) });
    sim.run_until(4_000, |_| false);
    sim.input(Input::Stop {
        now: Millis(sim.now),
    });
    assert_eq!(sim.commands().last(), Some(&ArmCommand::HoldPosition));
    let n = sim.commands().count();
    sim.run_until(sim.now + 20_000, |_| false);
    assert_eq!(sim.commands().count(), n, "nothing after stop");
    assert!(sim.events.iter().any(|(_, e)| *e == PlannerEvent::Stopped));
}
