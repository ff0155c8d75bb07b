//! `hrc-station`: the station binary.
fn main() -> anyhow::Result<()> {
    Ok(())
}
