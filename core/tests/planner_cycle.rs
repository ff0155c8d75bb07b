//! Full inspection cycles through the planner with the fake arm and a scripted operator: every
//! rank × material, the object picked, presented slowly, placed in its tray, the result on
//! "disk" before the arm places it; and the trace replays exactly.

mod planner_harness;

use hrc_core::arm::{forward, ToolPose};
use hrc_core::planner::{
    ArmCommand, Input, Mode, Outcome, Output, Planner, PlannerConfig, PlannerEvent, StationLayout,
    Target,
};
use hrc_core::pose::{Pose, PoseKind};
use planner_harness::{Answer, Rec, Sim};

fn near(a: &ToolPose, b: &ToolPose, mm: f32) -> bool {
    (a.x_mm - b.x_mm).abs() < mm && (a.y_mm - b.y_mm).abs() < mm && (a.z_mm - b.z_mm).abs() < mm
}

fn all_answers() -> Vec<(Pose, Pose)> {
    let ranks = Pose::ALL.into_iter().filter(|p| p.kind() == PoseKind::Rank);
    ranks
        .flat_map(|r| {
            Pose::ALL
                .into_iter()
                .filter(|p| p.kind() == PoseKind::Material)
                .map(move |m| (r, m))
        })
        .collect()
}

#[test]
fn all_45_results_are_filed_and_placed() {
    let answers = all_answers();
    assert_eq!(answers.len(), 45);
    let mut sim = Sim::new(answers.iter().map(|(r, m)| Answer::Give(*r, *m)));
    let layout = StationLayout::default();
    for (k, (rank, material)) in answers.iter().enumerate() {
        let cycle = k as u32 + 1;
        sim.cycle(120_000);
        assert_eq!(
            sim.planner.mode(),
            Mode::Ready,
            "cycle {cycle} did not finish"
        );
        // Exactly one confirmation, on disk, with the right place.
        let place = layout.place(*rank, *material).unwrap();
        let confirmed: Vec<_> = sim
            .events
            .iter()
            .filter(
                |(_, e)| matches!(e, PlannerEvent::ResultConfirmed { cycle: c, .. } if *c == cycle),
            )
            .collect();
        assert_eq!(confirmed.len(), 1);
        assert_eq!(
            confirmed[0].1,
            PlannerEvent::ResultConfirmed {
                cycle,
                rank: *rank,
                material: *material,
                place
            }
        );
        assert_eq!(sim.disk.last(), Some(&confirmed[0].1));
        assert!(sim.events.iter().any(|(_, e)| *e
            == PlannerEvent::CycleDone {
                cycle,
                outcome: Outcome::Filed {
                    rank: *rank,
                    material: *material
                }
            }));
        // The object went where the result says, after the result was confirmed.
        let rel = sim.arm.releases.last().unwrap();
        assert!(near(&rel.at, &place, 2.0), "{rel:?} vs {place:?}");
        assert!(rel.time >= confirmed[0].0);
        // Picked at the pick pose; back home.
        assert!(near(sim.arm.picks.last().unwrap(), &layout.pick, 2.0));
        assert!(near(&sim.arm.tool(), &forward(&layout.home), 2.0));
    }
    assert_eq!(sim.arm.picks.len(), 45);
    assert_eq!(sim.arm.releases.len(), 45);
    assert_eq!(sim.disk.len(), 45);
    // Reduced speed near the operator, sampled every 0.5 ms of every move the servos ran.
    assert!(
        sim.arm.max_zone_speed <= 250.0,
        "{}",
        sim.arm.max_zone_speed
    );
    assert!(sim.arm.max_zone_speed > 100.0, "zone never entered fast?");
    assert!(sim.arm.limit_violations.is_empty());
    sim.check_invariants();
}

#[test]
fn cycle_order_and_commands() {
    let mut sim = Sim::new([Answer::Give(Pose::RB, Pose::M4)]);
    sim.cycle(120_000);
    let targets: Vec<Target> = sim
        .events
        .iter()
        .filter_map(|(_, e)| match e {
            PlannerEvent::Moving { target, .. } => Some(*target),
            _ => None,
        })
        .collect();
    let (rank, material) = (Pose::RB, Pose::M4);
    assert_eq!(
        targets,
        [
            Target::Home,
            Target::PickApproach,
            Target::Pick,
            Target::PickApproach,
            Target::Present,
            Target::PlaceApproach { rank, material },
            Target::Place { rank, material },
            Target::PlaceApproach { rank, material },
            Target::Home,
        ]
    );
    // Torque on first; the gripper opens before the pick and closes at the pick.
    let cmds: Vec<&ArmCommand> = sim.commands().collect();
    assert_eq!(cmds[0], &ArmCommand::TorqueOn);
    assert!(cmds
        .iter()
        .all(|c| !matches!(c, ArmCommand::TorqueOff | ArmCommand::HoldPosition)));
    // The arm waited at the presentation pose until the result was logged: the move to the
    // place approach comes after ResultLogged in the trace.
    let logged = sim
        .trace
        .iter()
        .position(|r| matches!(r, Rec::In(Input::ResultLogged { .. })))
        .unwrap();
    let place_move = sim
        .trace
        .iter()
        .position(|r| {
            matches!(
                r,
                Rec::Out(Output::Event(PlannerEvent::Moving {
                    target: Target::PlaceApproach { .. },
                    ..
                }))
            )
        })
        .unwrap();
    assert!(logged < place_move);
    // A second Start from ready runs the next cycle without re-homing first.
    let mut sim = Sim::new([
        Answer::Give(Pose::RA, Pose::M1),
        Answer::Give(Pose::RE, Pose::M9),
    ]);
    sim.cycle(120_000);
    let n = sim.events.len();
    sim.cycle(120_000);
    let second: Vec<Target> = sim.events[n..]
        .iter()
        .filter_map(|(_, e)| match e {
            PlannerEvent::Moving { target, .. } => Some(*target),
            _ => None,
        })
        .collect();
    assert_eq!(second[0], Target::PickApproach);
    assert_eq!(sim.planner.cycle(), 2);
    sim.check_invariants();
}

#[test]
fn trace_is_serde_and_replays_exactly() {
    let mut sim = Sim::new([Answer::Give(Pose::RC, Pose::M2), Answer::Silent]);
    sim.cycle(120_000);
    sim.cycle(200_000);
    let json = serde_json::to_string(&sim.trace).unwrap();
    let trace: Vec<Rec> = serde_json::from_str(&json).unwrap();
    assert_eq!(trace, sim.trace);
    // Feed only the inputs to a fresh planner: the outputs are identical.
    let mut p = Planner::new(PlannerConfig::default(), StationLayout::default()).unwrap();
    let mut replay = Vec::new();
    for r in &trace {
        if let Rec::In(i) = r {
            replay.push(Rec::In(i.clone()));
            p.handle_input(i.clone());
            loop {
                let o = p.poll_output();
                let end = matches!(o, Output::Timeout(_));
                replay.push(Rec::Out(o));
                if end {
                    break;
                }
            }
        }
    }
    assert_eq!(replay, trace);
}
