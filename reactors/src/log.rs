//! The non-reactive reactor: the logged future, whatever the plan.

use scenarios::case::{Case, PlanKind};

use crate::{LogDriver, ObjectDriver, Reactor, ReactorError, check_inputs, logged_future};

/// Log replay: the object's logged future for every plan (DESIGN.md, step 3, `log`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LogReplay;

impl Reactor for LogReplay {
    fn react(
        &self,
        case: &Case,
        _plan: PlanKind,
        plan_xy_m: &[[f32; 2]],
        _case_seed: u64,
    ) -> Result<Vec<[f32; 2]>, ReactorError> {
        check_inputs(case, plan_xy_m)?;
        Ok(logged_future(case))
    }

    fn driver(&self, case: &Case, _case_seed: u64) -> Result<ObjectDriver, ReactorError> {
        check_inputs(case, &logged_future(case))?;
        Ok(ObjectDriver::Log(LogDriver::new(case)))
    }

    fn name(&self) -> &'static str {
        "log"
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::{crossing_case, logged_plan};

    #[test]
    fn every_plan_gets_the_log() {
        let case = crossing_case();
        let plan = logged_plan(&case);
        for kind in PlanKind::ALL {
            for seed in [0, 1, u64::MAX] {
                let out = LogReplay.react(&case, kind, &plan, seed).unwrap();
                assert_eq!(out, &case.object.xy_m[11..]);
            }
        }
    }
}
