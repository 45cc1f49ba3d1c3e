//! Closed-loop rollouts in a Rerun recording (layout in [`super`]): per
//! recorded case its map once, then per predictor every agent's box at every step on
//! `sim_time`, the path each drove, and at every replan the three plans (the chosen one wider)
//! with the forecast under each, labelled with the sample weights; a summary of the metrics.

use rerun::{LineStrips2D, RecordingStream, TextDocument};
use scenarios::case::PlanKind;

use super::Recorder;
use super::draw::{
    CASE_TIMELINE, LogResult, SIM_TIME_TIMELINE, box_outline_m, color, entity_name, log_boxes,
    log_map, view_xy,
};
use crate::Result;
use crate::engine::dataset::CaseSet;
use crate::engine::rollout::{AgentRole, RecordedRollouts, Rollout, RolloutHistory};

/// Colours by role: ego, object, other agents.
const EGO_RGBA: [u8; 4] = [220, 40, 60, 255];
const OBJECT_RGBA: [u8; 4] = [30, 110, 220, 255];
const OTHER_RGBA: [u8; 4] = [120, 120, 120, 255];
/// Plan colours, class order (conservative, normal, aggressive).
const PLAN_RGBA: [[u8; 4]; 3] = [[0, 158, 115, 255], [230, 159, 0, 255], [204, 121, 167, 255]];
/// Colour of the PDM planner's proposals (its stops in the conservative plan's colour).
const PROPOSAL_RGBA: [u8; 4] = [86, 180, 233, 255];

/// The colour of a candidate: the paper's plans by class, the PDM planner's stops like the
/// conservative plan and its other proposals in one colour.
fn plan_rgba(label: &str) -> [u8; 4] {
    match PlanKind::ALL.iter().position(|k| k.name() == label) {
        Some(i) => PLAN_RGBA[i],
        None if label.starts_with("stop") => PLAN_RGBA[0],
        None => PROPOSAL_RGBA,
    }
}

impl Recorder {
    /// Records the rollouts of `cases` (cases of `set`, their maps recovered from its source),
    /// one case per step of the `case` timeline.
    pub fn record_rollouts(&mut self, set: &CaseSet, cases: &[RecordedRollouts]) -> Result<()> {
        let ids: Vec<&str> = cases
            .iter()
            .map(|c| set.cases[c.index].id.as_str())
            .collect();
        let maps = set.maps_of(&ids)?;
        for (recorded, map) in cases.iter().zip(&maps) {
            let rank = self.next_case();
            let case = &set.cases[recorded.index];
            let stream = self.stream();
            stream.reset_time();
            stream.set_time_sequence(CASE_TIMELINE, rank);
            let mut result = log_map(stream, map, case.origin_m);
            for (name, rollout) in &recorded.rollouts {
                result =
                    result.and_then(|()| log_rollout(stream, rank, &entity_name(name), rollout));
            }
            stream.reset_time();
            stream.set_time_sequence(CASE_TIMELINE, rank);
            result = result.and_then(|()| {
                stream.log(
                    "summary",
                    &TextDocument::from_markdown(summary(&case.id, &recorded.rollouts)),
                )
            });
            self.check(result)?;
        }
        Ok(())
    }
}

fn agent_name(role: AgentRole, track_id: i32) -> (String, [u8; 4]) {
    match role {
        AgentRole::Ego => ("ego".into(), EGO_RGBA),
        AgentRole::Object => ("object".into(), OBJECT_RGBA),
        AgentRole::Other => (format!("other_{track_id}"), OTHER_RGBA),
    }
}

/// The runs of consecutive present poses of agent `i` as strips (an absent step breaks them).
fn track_strips(h: &RolloutHistory, i: usize) -> Vec<Vec<[f32; 2]>> {
    let mut strips = vec![Vec::new()];
    for frame in &h.frames {
        match frame.poses.get(i).copied().flatten() {
            Some(p) => strips
                .iter_mut()
                .last()
                .into_iter()
                .for_each(|s| s.push(view_xy(p.xy_m))),
            None if strips.last().is_some_and(|s| !s.is_empty()) => strips.push(Vec::new()),
            None => {}
        }
    }
    strips.retain(|s| s.len() > 1);
    strips
}

fn log_rollout(stream: &RecordingStream, rank: i64, name: &str, rollout: &Rollout) -> LogResult {
    let h = &rollout.history;
    let base = format!("world/rollout/{name}");
    for (i, agent) in h.agents.iter().enumerate() {
        let (label, rgba) = agent_name(agent.role, agent.track_id);
        let (times, outlines): (Vec<f64>, Vec<[[f32; 2]; 5]>) = h
            .frames
            .iter()
            .filter_map(|f| {
                let p = f.poses.get(i).copied().flatten()?;
                Some((
                    f.time_s,
                    box_outline_m(p.xy_m, p.heading_rad, agent.length_m, agent.width_m),
                ))
            })
            .unzip();
        log_boxes(
            stream,
            &format!("{base}/agents/{label}/box"),
            rank,
            &times,
            &outlines,
            rgba,
        )?;
        stream.log(
            format!("{base}/agents/{label}/track"),
            &LineStrips2D::new(track_strips(h, i))
                .with_colors([color(rgba)])
                .with_radii([0.08]),
        )?;
    }
    for replan in &h.replans {
        let time_s = h
            .frames
            .get(replan.step)
            .map_or(replan.step as f64 * f64::from(h.step_s), |f| f.time_s);
        stream.set_duration_secs(SIM_TIME_TIMELINE, time_s);
        for (k, label) in replan.labels.iter().enumerate() {
            let width = if k == replan.chosen { 0.35 } else { 0.12 };
            let rgba = plan_rgba(label);
            let plan: Vec<[f32; 2]> = replan.plans[k].xy_m.iter().map(|&p| view_xy(p)).collect();
            stream.log(
                format!("{base}/plans/{label}"),
                &LineStrips2D::new([plan])
                    .with_colors([color(rgba)])
                    .with_radii([width])
                    .with_labels([format!("{label} u={:.2}", replan.utilities[k])]),
            )?;
            let Some(forecasts) = &replan.forecasts else {
                continue;
            };
            let forecast = &forecasts[k];
            let samples: Vec<Vec<[f32; 2]>> = forecast
                .samples()
                .iter()
                .map(|s| s.iter().map(|&p| view_xy(p)).collect())
                .collect();
            stream.log(
                format!("{base}/forecast/{label}"),
                &LineStrips2D::new(samples)
                    .with_colors(forecast.weights().iter().map(|&w| {
                        let mut c = rgba;
                        c[3] = (60.0 + 195.0 * w.clamp(0.0, 1.0)) as u8;
                        color(c)
                    }))
                    .with_radii(forecast.weights().iter().map(|&w| 0.05 + 0.25 * w))
                    .with_labels(forecast.weights().iter().map(|w| format!("w={w:.2}"))),
            )?;
        }
    }
    Ok(())
}

/// Markdown summary of a case's rollouts: one row per predictor.
fn summary(case_id: &str, rollouts: &[(String, Rollout)]) -> String {
    let mut text = format!(
        "## {case_id} (closed loop)\n\n| predictor | collision | min distance (m) | min TTC (s) | ego progress (m) | plans chosen |\n|---|---|---|---|---|---|\n"
    );
    for (name, r) in rollouts {
        let m = &r.metrics;
        let chosen: Vec<&str> = m.chosen.clone();
        text.push_str(&format!(
            "| {name} | {} | {:.2} | {} | {:.1} | {} |\n",
            m.collision
                .as_ref()
                .map_or("none".to_string(), |c| format!("{c:?}")),
            m.min_distance_m,
            m.min_ttc_s.map_or("-".into(), |t| format!("{t:.2}")),
            m.ego_progress_m,
            chosen.join(", ")
        ));
    }
    text
}
