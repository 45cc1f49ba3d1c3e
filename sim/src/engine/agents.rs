//! The agents of a task's cases: the interactive pair, or for the warning task the ego, the
//! object and the N - 2 nearest others (the paper's appendix: 4), with the synthetic background
//! traffic that supplies them. Checked once against the task.

use planner::Task;
use scenarios::case::{Case, SkipReason};

use super::dataset::{CaseSet, synthetic_case_set_with_background};
use crate::{Error, Result};

/// How many agents a task's cases carry, checked against the task ([`Agents::new`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Agents {
    task: Task,
    agents: usize,
    background: usize,
}

impl Agents {
    /// The agents of `task`: `agents` (at least 2, more only for warning) and
    /// `background_agents` background vehicles per synthetic scenario (default 2 (N - 2), the
    /// others to choose the N - 2 nearest from). Errors when the task cannot use the count.
    pub fn new(task: Task, agents: usize, background_agents: Option<usize>) -> Result<Self> {
        if agents < 2 || (agents > 2 && task != Task::Warning) {
            return Err(Error::Agents { agents });
        }
        Ok(Self {
            task,
            agents,
            background: background_agents.unwrap_or(2 * (agents - 2)),
        })
    }

    /// The interactive pair alone, without background traffic, for `task`.
    pub fn pair(task: Task) -> Self {
        Self {
            task,
            agents: 2,
            background: 0,
        }
    }

    /// Agents per case (2 outside the warning task).
    pub fn count(&self) -> usize {
        self.agents
    }

    /// Background vehicles per synthetic scenario.
    pub fn background(&self) -> usize {
        self.background
    }

    /// `count` synthetic pairs of generator seed `generator_seed` with this background traffic,
    /// ready for the task ([`Agents::prepare`]).
    pub fn synthetic_set(&self, generator_seed: u64, count: u64, run_seed: u64) -> Result<CaseSet> {
        let set =
            synthetic_case_set_with_background(generator_seed, count, run_seed, self.background)?;
        Ok(self.prepare(set))
    }

    /// `set` ready for the task, each case as [`Agents::prepare_case`] leaves it (the cases
    /// with fewer agents counted as skipped), its source as [`Agents::source`] says.
    pub fn prepare(&self, set: CaseSet) -> CaseSet {
        if self.task != Task::Warning {
            return set;
        }
        let mut prepared = CaseSet {
            source: self.source(set.source),
            scenarios: set.scenarios,
            skipped: set.skipped,
            cases: Vec::with_capacity(set.cases.len()),
        };
        for case in set.cases {
            prepared.push(self.prepare_case(case));
        }
        prepared
    }

    /// One case ready for the task: for warning, which scores every agent a case carries, the
    /// case keeps the `N - 2` nearest others that are valid throughout ([`Case::with_others`];
    /// none for the pair alone), and a case with fewer is skipped as `too_few_agents`; planning
    /// cases are used as they are.
    pub fn prepare_case(&self, case: Case) -> Result<Case, SkipReason> {
        if self.task == Task::Warning {
            case.with_others(self.agents.saturating_sub(2))
        } else {
            Ok(case)
        }
    }

    /// A set's source once prepared: with more than the pair, it says how many agents.
    pub fn source(&self, source: String) -> String {
        if self.task == Task::Warning && self.agents > 2 {
            format!("{source} ({} agents per case)", self.agents)
        } else {
            source
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn more_than_the_pair_needs_the_warning_task() {
        let four = Agents::new(Task::Warning, 4, None).unwrap();
        assert_eq!((four.count(), four.background()), (4, 4));
        assert_eq!(
            Agents::new(Task::Warning, 4, Some(1)).unwrap().background(),
            1
        );
        assert_eq!(
            Agents::new(Task::Planning, 2, None).unwrap().background(),
            0
        );
        let e = Agents::new(Task::Planning, 4, None).unwrap_err();
        assert!(e.to_string().contains("needs the warning task"), "{e}");
        assert!(Agents::new(Task::Warning, 1, None).is_err());
    }
}
