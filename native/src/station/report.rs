//! What a run prints and returns: a line per cycle ([`CycleReport`]) and the run's
//! [`Summary`].

use hrc_core::planner::Fault;
use hrc_core::pose::Pose;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt;

/// How one cycle went, as printed and summarised.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CycleReport {
    /// Cycle number.
    pub cycle: u32,
    /// What the operator meant (simulation only).
    pub intended: Option<(Pose, Pose)>,
    /// What was filed; `None` = unresolved (or cut short by a fault).
    pub filed: Option<(Pose, Pose)>,
    /// From CycleStarted to CycleDone, ms.
    pub cycle_ms: u64,
    /// Prompts repeated after a time-out or a fist cancel.
    pub reprompts: u32,
    /// Misreads the operator corrected (simulation only).
    pub corrections: u32,
}

impl fmt::Display for CycleReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let pair = |p: Option<(Pose, Pose)>| {
            p.map_or_else(
                || "—".to_owned(),
                |(r, m)| format!("{}/{}", r.label(), m.label()),
            )
        };
        write!(f, "cycle {:>3}: ", self.cycle)?;
        if self.intended.is_some() {
            write!(f, "meant {:<5} ", pair(self.intended))?;
        }
        let filed = if self.filed.is_some() {
            pair(self.filed)
        } else {
            "unresolved".to_owned()
        };
        write!(
            f,
            "filed {:<10} {:>6.1} s  re-prompts {}",
            filed,
            self.cycle_ms as f64 / 1000.0,
            self.reprompts
        )?;
        if self.intended.is_some() {
            write!(f, "  corrections {}", self.corrections)?;
            if self.filed.is_some() && self.filed != self.intended {
                write!(f, "  MISMATCH")?;
            }
        }
        Ok(())
    }
}

/// The whole run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// Every finished cycle.
    pub cycles: Vec<CycleReport>,
    /// The fault that ended the run, if one did, and the cycle it struck in.
    pub fault: Option<(u32, Fault)>,
    /// Records written to the log in this run.
    pub logged: u32,
    /// Bus exchanges asked again after a missed or garbled reply.
    pub bus_retries: u32,
}

impl Summary {
    /// Results filed per rank label.
    #[must_use]
    pub fn per_rank(&self) -> BTreeMap<&'static str, u32> {
        let mut m = BTreeMap::new();
        for (r, _) in self.cycles.iter().filter_map(|c| c.filed) {
            *m.entry(r.label()).or_insert(0) += 1;
        }
        m
    }

    /// Results filed per material label.
    #[must_use]
    pub fn per_material(&self) -> BTreeMap<&'static str, u32> {
        let mut m = BTreeMap::new();
        for (_, mat) in self.cycles.iter().filter_map(|c| c.filed) {
            *m.entry(mat.label()).or_insert(0) += 1;
        }
        m
    }

    /// Cycles without a result.
    #[must_use]
    pub fn unresolved(&self) -> usize {
        self.cycles.iter().filter(|c| c.filed.is_none()).count()
    }

    /// Filed results that differ from what the operator meant (simulation).
    #[must_use]
    pub fn mismatches(&self) -> usize {
        self.cycles
            .iter()
            .filter(|c| c.intended.is_some() && c.filed.is_some() && c.filed != c.intended)
            .count()
    }
}

impl fmt::Display for Summary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let n = self.cycles.len();
        let times: Vec<u64> = self.cycles.iter().map(|c| c.cycle_ms).collect();
        let mean = if n == 0 {
            0.0
        } else {
            times.iter().sum::<u64>() as f64 / n as f64 / 1000.0
        };
        let max = times.iter().max().copied().unwrap_or(0) as f64 / 1000.0;
        let list = |m: BTreeMap<&str, u32>| {
            let v: Vec<String> = m.iter().map(|(k, c)| format!("{k}:{c}")).collect();
            if v.is_empty() {
                "none".to_owned()
            } else {
                v.join(" ")
            }
        };
        writeln!(
            f,
            "{n} cycles, {} filed, {} unresolved, {} logged",
            n - self.unresolved(),
            self.unresolved(),
            self.logged
        )?;
        writeln!(f, "per rank:     {}", list(self.per_rank()))?;
        writeln!(f, "per material: {}", list(self.per_material()))?;
        writeln!(f, "cycle time:   mean {mean:.1} s, max {max:.1} s")?;
        let reprompts: u32 = self.cycles.iter().map(|c| c.reprompts).sum();
        let corrections: u32 = self.cycles.iter().map(|c| c.corrections).sum();
        write!(f, "re-prompts:   {reprompts}")?;
        if self.cycles.iter().any(|c| c.intended.is_some()) {
            write!(
                f,
                "\noperator corrections of misreads: {corrections}; filed ≠ meant: {}",
                self.mismatches()
            )?;
        }
        if self.bus_retries > 0 {
            write!(
                f,
                "\nservo bus: {} replies missed or garbled and asked again (a few a day is line noise; more point to a loose cable, the bus's 12 V supply or the adapter's latency timer)",
                self.bus_retries
            )?;
        }
        if let Some((cycle, fault)) = &self.fault {
            write!(f, "\nstopped by a fault in cycle {cycle}: {fault:?}")?;
        }
        Ok(())
    }
}
