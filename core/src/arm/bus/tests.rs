//! Byte-exact packets of every command and start-up write, limit refusals, and the
//! property that no goal outside the limits reaches the bus. Expected packets not quoted
//! from robot.md §1.7 were computed independently of this crate (a short script with the
//! CRC and stuffing rules of robot.md §1.3–1.4).

use super::*;
use crate::arm::{rad_to_ticks, JointAngles};
use alloc::vec;
use hex_literal::hex;
use proptest::prelude::*;

fn writes(cmd: &ArmCommand) -> Vec<BusWrite> {
    match command_writes(cmd, ArmIds::default(), &ArmLimits::default()) {
        Ok(CommandWrites::Write(w)) => w,
        other => panic!("{other:?}"),
    }
}

fn packets(w: &[BusWrite]) -> Vec<Vec<u8>> {
    w.iter().map(|w| w.to_packet().unwrap()).collect()
}

fn move_to(goal: [f32; 4]) -> ArmCommand {
    ArmCommand::MoveJoints {
        goal: JointAngles(goal),
        profile_velocity: [1000, 1100, 1200, 1300],
        profile_acceleration: [200, 210, 220, 230],
        duration_ms: 1300,
    }
}

#[test]
fn generic_writes_match_the_manual_examples() {
    // robot.md §1.7: "Sync Write 116/4 ID1=150, ID2=170" and "Write ID 1 Goal Position(116)
    // = 512".
    let sync = BusWrite::sync(xm430::GOAL_POSITION, [(1, 150), (2, 170)]);
    assert_eq!(
        sync.to_packet().unwrap(),
        hex!("FF FF FD 00 FE 11 00 83 74 00 04 00 01 96 00 00 00 02 AA 00 00 00 82 87")
    );
    let single = BusWrite::single(1, xm430::GOAL_POSITION, 512);
    assert_eq!(
        single.to_packet().unwrap(),
        hex!("FF FF FD 00 01 09 00 03 74 00 00 02 00 00 CA 89")
    );
    // encode appends.
    let mut out = vec![0xAA];
    single.encode(&mut out).unwrap();
    assert_eq!(out.len(), 1 + 16);
    assert_eq!(out[0], 0xAA);
}

#[test]
fn torque_on_and_off_are_one_sync_write_to_all_five() {
    assert_eq!(
        packets(&writes(&ArmCommand::TorqueOn)),
        [
            hex!("FF FF FD 00 FE 11 00 83 40 00 01 00 0B 01 0C 01 0D 01 0E 01 0F 01 00 1C")
                .to_vec()
        ]
    );
    assert_eq!(
        packets(&writes(&ArmCommand::TorqueOff)),
        [
            hex!("FF FF FD 00 FE 11 00 83 40 00 01 00 0B 00 0C 00 0D 00 0E 00 0F 00 19 9B")
                .to_vec()
        ]
    );
    assert!(writes(&ArmCommand::TorqueOn)
        .iter()
        .all(|w| w.kind() == WriteKind::Sync));
}

#[test]
fn move_joints_writes_acceleration_velocity_then_goal_to_the_joints() {
    // Home [0, −1, 0.7, 0.3] rad = ticks 2048, 1396, 2504, 2244.
    let cmd = move_to([0.0, -1.0, 0.7, 0.3]);
    let w = writes(&cmd);
    let items: Vec<Item> = w.iter().map(BusWrite::item).collect();
    assert_eq!(
        items,
        [
            xm430::PROFILE_ACCELERATION,
            xm430::PROFILE_VELOCITY,
            xm430::GOAL_POSITION
        ]
    );
    assert_eq!(
        w[2].values().collect::<Vec<_>>(),
        [(11, 2048), (12, 1396), (13, 2504), (14, 2244)]
    );
    assert_eq!(
        packets(&w),
        [
            hex!("FF FF FD 00 FE 1B 00 83 6C 00 04 00 0B C8 00 00 00 0C D2 00 00 00 0D DC 00 00 00 0E E6 00 00 00 43 7A").to_vec(),
            hex!("FF FF FD 00 FE 1B 00 83 70 00 04 00 0B E8 03 00 00 0C 4C 04 00 00 0D B0 04 00 00 0E 14 05 00 00 32 32").to_vec(),
            hex!("FF FF FD 00 FE 1B 00 83 74 00 04 00 0B 00 08 00 00 0C 74 05 00 00 0D C8 09 00 00 0E C4 08 00 00 C6 EF").to_vec(),
        ]
    );
}

#[test]
fn goals_and_profiles_go_out_as_four_byte_twos_complement() {
    // With wide limits, −4 rad is tick −560 = 0xFFFFFDD0.
    let limits = ArmLimits {
        min_rad: [-10.0; 4],
        max_rad: [10.0; 4],
        ..ArmLimits::default()
    };
    let cmd = ArmCommand::MoveJoints {
        goal: JointAngles([-4.0, 0.0, 0.0, 0.0]),
        // 0xFFFDFFFF: sent as given (the servo range-checks it), and stuffed on the wire.
        profile_velocity: [0; 4],
        profile_acceleration: [0xFFFD_FFFF, 0, 0, 0],
        duration_ms: 0,
    };
    let Ok(CommandWrites::Write(w)) = command_writes(&cmd, ArmIds::default(), &limits) else {
        panic!("refused");
    };
    assert_eq!(
        w[0].to_packet().unwrap(),
        hex!("FF FF FD 00 FE 1C 00 83 6C 00 04 00 0B FF FF FD FD FF 0C 00 00 00 00 0D 00 00 00 00 0E 00 00 00 00 BA DA")
    );
    assert_eq!(
        w[2].to_packet().unwrap(),
        hex!("FF FF FD 00 FE 1B 00 83 74 00 04 00 0B D0 FD FF FF 0C 00 08 00 00 0D 00 08 00 00 0E 00 08 00 00 13 5E")
    );
    assert_eq!(w[2].values().next(), Some((11, -560)));
}

#[test]
fn gripper_is_one_write_to_the_gripper() {
    let w = writes(&ArmCommand::Gripper {
        opening_mm: 60.0,
        ticks: 2559,
    });
    assert_eq!(w.len(), 1);
    assert_eq!(w[0].kind(), WriteKind::Single);
    assert_eq!(
        w[0].to_packet().unwrap(),
        hex!("FF FF FD 00 0F 09 00 03 74 00 FF 09 00 00 A9 45")
    );
    // robot.md §1.7 "Goal Position ID 11 = 2048", with the gripper on ID 11.
    let ids = ArmIds {
        joints: [1, 2, 3, 4],
        gripper: 11,
    };
    let cmd = ArmCommand::Gripper {
        opening_mm: 42.0,
        ticks: 2048,
    };
    let Ok(CommandWrites::Write(w)) = command_writes(&cmd, ids, &ArmLimits::default()) else {
        panic!("refused");
    };
    assert_eq!(
        w[0].to_packet().unwrap(),
        hex!("FF FF FD 00 0B 09 00 03 74 00 00 08 00 00 C0 49")
    );
}

#[test]
fn hold_position_reads_present_then_writes_it_as_goal() {
    let ids = ArmIds::default();
    let Ok(CommandWrites::ReadThenHold(read)) =
        command_writes(&ArmCommand::HoldPosition, ids, &ArmLimits::default())
    else {
        panic!("hold must read first");
    };
    // robot.md §1.7 "Sync Read 132/4 IDs 11–15" and "Sync Write 116/4 IDs 11–15 = 2048".
    assert_eq!(
        read.to_packet().unwrap(),
        hex!("FF FF FD 00 FE 0C 00 82 84 00 04 00 0B 0C 0D 0E 0F 32 16")
    );
    assert_eq!((read.address(), read.length()), (132, 4));
    assert_eq!(
        hold_position_write(ids, [2048; 5]).to_packet().unwrap(),
        hex!("FF FF FD 00 FE 20 00 83 74 00 04 00 0B 00 08 00 00 0C 00 08 00 00 0D 00 08 00 00 0E 00 08 00 00 0F 00 08 00 00 DC F6")
    );
    assert_eq!(
        hold_position_write(ids, [2100, 1396, 2504, 2244, 3126]).to_packet().unwrap(),
        hex!("FF FF FD 00 FE 20 00 83 74 00 04 00 0B 34 08 00 00 0C 74 05 00 00 0D C8 09 00 00 0E C4 08 00 00 0F 36 0C 00 00 F8 1B")
    );
}

#[test]
fn each_joint_refuses_goals_outside_its_limits_and_nan() {
    let l = ArmLimits::default();
    for j in 0..4 {
        let bad = [
            l.max_rad[j] + 0.01,
            l.min_rad[j] - 0.01,
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
        ];
        for q in bad {
            let mut goal = [0.0; 4];
            goal[j] = q;
            match command_writes(&move_to(goal), ArmIds::default(), &l) {
                Err(CommandRefused::JointOutOfLimits {
                    joint,
                    goal_rad,
                    min_rad,
                    max_rad,
                }) => {
                    assert_eq!(usize::from(joint), j + 1);
                    assert!(goal_rad == q || (q.is_nan() && goal_rad.is_nan()));
                    assert_eq!((min_rad, max_rad), (l.min_rad[j], l.max_rad[j]));
                }
                other => panic!("joint {} goal {q}: {other:?}", j + 1),
            }
        }
        // The limits themselves are inside.
        for q in [l.min_rad[j], l.max_rad[j]] {
            let mut goal = [0.0; 4];
            goal[j] = q;
            assert!(command_writes(&move_to(goal), ArmIds::default(), &l).is_ok());
        }
    }
    // The first offending joint is named, with its goal and range.
    let e = command_writes(&move_to([0.0, 2.5, 9.0, 0.0]), ArmIds::default(), &l).unwrap_err();
    let msg = alloc::string::ToString::to_string(&e);
    assert!(
        msg.starts_with("joint 2 goal 2.5 rad is outside -1.5 … 1.5 rad"),
        "{msg}"
    );
}

#[test]
fn setup_writes_nothing_when_the_modes_match() {
    let ids = ArmIds::default();
    for (id, want) in wanted_modes(ids, DriveProfile::TimeBased) {
        assert!(setup_writes(id, want, want).is_empty());
    }
}

#[test]
fn setup_turns_torque_off_then_writes_the_eeprom_items() {
    let ids = ArmIds::default();
    let wanted = wanted_modes(ids, DriveProfile::TimeBased);
    let factory = ServoModes {
        operating_mode: 3,
        drive_mode: 0,
        return_delay: 250,
    };
    let (id, want) = wanted[0];
    assert_eq!(id, 11);
    assert_eq!(
        packets(&setup_writes(id, factory, want)),
        [
            hex!("FF FF FD 00 0B 06 00 03 40 00 00 7E EC").to_vec(),
            hex!("FF FF FD 00 0B 06 00 03 0B 00 03 E8 E9").to_vec(),
            hex!("FF FF FD 00 0B 06 00 03 0A 00 04 EE E9").to_vec(),
            hex!("FF FF FD 00 0B 06 00 03 09 00 00 C9 69").to_vec(),
        ]
    );
    let (id, want) = wanted[4];
    assert_eq!(id, 15);
    assert_eq!(
        packets(&setup_writes(id, factory, want)),
        [
            hex!("FF FF FD 00 0F 06 00 03 40 00 00 3D 68").to_vec(),
            hex!("FF FF FD 00 0F 06 00 03 0B 00 05 BF 6D").to_vec(),
            hex!("FF FF FD 00 0F 06 00 03 0A 00 05 A8 ED").to_vec(),
            hex!("FF FF FD 00 0F 06 00 03 09 00 00 8A ED").to_vec(),
        ]
    );
    assert!(setup_writes(id, factory, want)
        .iter()
        .all(|w| w.kind() == WriteKind::Single));
    assert_eq!(
        gripper_current_write(ids).to_packet().unwrap(),
        hex!("FF FF FD 00 0F 07 00 03 66 00 C8 00 60 75")
    );
}

#[test]
fn joint_drive_mode_follows_the_profile() {
    let ids = ArmIds::default();
    let time = wanted_modes(ids, DriveProfile::TimeBased);
    let vel = wanted_modes(ids, DriveProfile::VelocityBased);
    for i in 0..4 {
        assert_eq!(time[i].1.drive_mode, 4);
        assert_eq!(vel[i].1.drive_mode, 0);
        assert_eq!(time[i].1.operating_mode, 3);
    }
    for modes in [time[4].1, vel[4].1] {
        assert_eq!((modes.operating_mode, modes.drive_mode), (5, 5));
    }
    assert!(time.iter().all(|(_, m)| m.return_delay == 0));
}

#[test]
fn an_invalid_id_is_an_encode_error_and_leaves_the_buffer() {
    let ids = ArmIds {
        joints: [11, 12, 13, 14],
        gripper: 253,
    };
    let Ok(CommandWrites::Write(w)) =
        command_writes(&ArmCommand::TorqueOn, ids, &ArmLimits::default())
    else {
        panic!("refused");
    };
    let mut out = vec![1, 2, 3];
    assert!(matches!(
        w[0].encode(&mut out),
        Err(EncodeError::InvalidId { id: 253, .. })
    ));
    assert_eq!(out, [1, 2, 3]);
}

fn any_goal() -> impl Strategy<Value = f32> {
    prop_oneof![
        4 => -4.0f32..4.0,
        1 => Just(f32::NAN),
        1 => Just(f32::INFINITY),
        1 => Just(f32::NEG_INFINITY),
        1 => any::<f32>(),
    ]
}

proptest! {
    /// For any MoveJoints goal, either the command is refused, or every Goal Position sent
    /// decodes back to a tick inside the limits' tick range.
    #[test]
    fn no_goal_outside_the_limits_reaches_the_bus(
        goal in proptest::array::uniform4(any_goal()),
        vel in proptest::array::uniform4(0u32..32_768),
        acc in proptest::array::uniform4(0u32..32_768),
    ) {
        let limits = ArmLimits::default();
        let cmd = ArmCommand::MoveJoints {
            goal: JointAngles(goal),
            profile_velocity: vel,
            profile_acceleration: acc,
            duration_ms: 1000,
        };
        let inside = goal
            .iter()
            .enumerate()
            .all(|(j, q)| q.is_finite() && *q >= limits.min_rad[j] && *q <= limits.max_rad[j]);
        match command_writes(&cmd, ArmIds::default(), &limits) {
            Err(CommandRefused::JointOutOfLimits { .. }) => prop_assert!(!inside),
            Ok(CommandWrites::Write(w)) => {
                prop_assert!(inside);
                let goal_write = w.iter().find(|w| w.item() == xm430::GOAL_POSITION);
                prop_assert!(goal_write.is_some());
                if let Some(w) = goal_write {
                    let packet = w.to_packet().unwrap();
                    prop_assert!(packet.len() >= 14);
                    for (j, e) in w.entries().enumerate() {
                        let tick = i32::from_le_bytes(e.data.try_into().unwrap());
                        let (lo, hi) = (
                            rad_to_ticks(limits.min_rad[j]),
                            rad_to_ticks(limits.max_rad[j]),
                        );
                        prop_assert!(lo <= tick && tick <= hi, "joint {} tick {tick} outside {lo}..={hi}", j + 1);
                    }
                }
            }
            Ok(other) => prop_assert!(false, "{other:?}"),
        }
    }
}
