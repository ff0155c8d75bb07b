//! Wire constants of Protocol 2.0: header, special IDs, instruction codes, length bounds.

/// The four header bytes that start every packet.
pub const HEADER: [u8; 4] = [0xFF, 0xFF, 0xFD, 0x00];
/// Broadcast ID: every servo executes the instruction.
pub const BROADCAST_ID: u8 = 0xFE;
/// Largest ID a servo can have.
pub const MAX_ID: u8 = 252;
/// Bytes before the instruction byte: header, ID, LEN (2).
pub const PREFIX_LEN: usize = 7;
/// Smallest LEN of an instruction packet: INST + CRC.
pub const MIN_INSTRUCTION_LEN: u16 = 3;
/// Smallest LEN of a status packet: INST (0x55) + ERR + CRC.
pub const MIN_STATUS_LEN: u16 = 4;
/// Bytes of a status packet around its parameters: prefix, INST, ERR, CRC.
pub const STATUS_OVERHEAD: usize = 11;
/// Bytes of an instruction packet around its parameters: prefix, INST, CRC.
pub const INSTRUCTION_OVERHEAD: usize = 10;

/// Instruction codes (the INST byte).
pub mod inst {
    /// Ping: answers model number and firmware version.
    pub const PING: u8 = 0x01;
    /// Read `length` bytes from `address`.
    pub const READ: u8 = 0x02;
    /// Write bytes at `address`.
    pub const WRITE: u8 = 0x03;
    /// Write held until [`ACTION`].
    pub const REG_WRITE: u8 = 0x04;
    /// Execute the registered write.
    pub const ACTION: u8 = 0x05;
    /// Restore factory settings.
    pub const FACTORY_RESET: u8 = 0x06;
    /// Restart the device.
    pub const REBOOT: u8 = 0x08;
    /// Reset the multi-turn revolution count.
    pub const CLEAR: u8 = 0x10;
    /// The INST byte of a status (return) packet.
    pub const STATUS: u8 = 0x55;
    /// One status per listed ID.
    pub const SYNC_READ: u8 = 0x82;
    /// Same address and length for every listed ID.
    pub const SYNC_WRITE: u8 = 0x83;
    /// One chained status for all listed IDs.
    pub const FAST_SYNC_READ: u8 = 0x8A;
    /// Per-ID address and length, one status per ID.
    pub const BULK_READ: u8 = 0x92;
    /// Per-ID address, length and data.
    pub const BULK_WRITE: u8 = 0x93;
    /// Per-ID address and length, one chained status.
    pub const FAST_BULK_READ: u8 = 0x9A;
}

/// Parameter bytes of the Clear instruction that reset the multi-turn count.
pub const CLEAR_MULTI_TURN: [u8; 5] = [0x01, 0x44, 0x58, 0x4C, 0x22];
