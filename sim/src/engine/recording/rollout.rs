//! Closed-loop rollouts in a Rerun recording (layout in [`super`]): per recorded case its map
//! once, then per predictor every agent's box at every step on the case's window of `sim_time`,
//! the paths ego and object drove, and at every replan the three plans (the chosen one wider,
//! labelled) with the forecast under each; a summary of the metrics; and its tab in the
//! blueprint, one view per predictor bounded to its pair and plans.

use rerun::blueprint::components::ContainerKind;
use rerun::{LineStrips2D, RecordingStream, TextDocument};
use scenarios::case::PlanKind;

use super::Recorder;
use super::blueprint::{Node, ViewBounds, ViewKind, group};
use super::case::{EGO_RGBA, OBJECT_RGBA, OTHERS_RGBA, short_id};
use super::draw::{
    BoxShape, PATH_ORDER, PLAN_RGB, SIM_TIME_TIMELINE, Samples, box_outline_m, color, entity_names,
    log_box_rows, log_map, plan_label, rgba, samples_strips, sim_time_s, view_xy,
};
use crate::Result;
use crate::engine::dataset::CaseSet;
use crate::engine::rollout::{AgentRole, RecordedRollouts, Rollout, RolloutHistory};

type LogResult<T = ()> = Result<T, rerun::RecordingStreamError>;

impl Recorder {
    /// Records the rollouts of `cases` (cases of `set`, their maps recovered from its source),
    /// each case on its own window of `sim_time`.
    pub fn record_rollouts(&mut self, set: &CaseSet, cases: &[RecordedRollouts]) -> Result<()> {
        let ids: Vec<&str> = cases
            .iter()
            .map(|c| set.cases[c.index].id.as_str())
            .collect();
        let maps = set.maps_of(&ids)?;
        for (recorded, map) in cases.iter().zip(&maps) {
            let case = &set.cases[recorded.index];
            let duration_s = recorded
                .rollouts
                .iter()
                .filter_map(|(_, r)| r.history.frames.last().map(|f| f.time_s))
                .fold(0.0, f64::max);
            let (rank, start_s) = self.case_window(duration_s);
            let base = format!("cases/{rank}");
            let stream = &self.stream;
            let models: Vec<String> = recorded.rollouts.iter().map(|(n, _)| n.clone()).collect();
            let names = entity_names(&models);
            let mut result = log_map(stream, &base, map, case.origin_m);
            let mut views = Vec::new();
            for (name, (_, rollout)) in names.iter().zip(&recorded.rollouts) {
                let logged = result.and_then(|()| {
                    log_rollout(stream, &format!("{base}/rollout/{name}"), start_s, rollout)
                });
                result = logged.map(|bounds| {
                    views.push(Node::bounded(
                        name.clone(),
                        format!("/{base}"),
                        vec![
                            "+ $origin/map/**".into(),
                            format!("+ $origin/rollout/{name}/**"),
                        ],
                        bounds,
                    ));
                });
            }
            let window_s = [start_s, start_s + duration_s];
            result = result.and_then(|()| {
                stream.log_static(
                    format!("{base}/summary"),
                    &TextDocument::from_markdown(summary(&case.id, &recorded.rollouts, window_s)),
                )
            });
            self.check(result)?;
            let text = Node::view(ViewKind::Text, "summary", format!("/{base}/summary"));
            let rollouts = group(ContainerKind::Horizontal, views);
            self.panels.cases.push(
                Node::container(
                    ContainerKind::Vertical,
                    rollouts.into_iter().chain([text]).collect(),
                )
                .with_shares(&[2.6, 1.0])
                .named(format!("{rank} {}", short_id(&case.id))),
            );
        }
        Ok(())
    }
}

/// The entity name and colour of an agent role.
fn agent_style(role: AgentRole) -> (&'static str, [u8; 4]) {
    match role {
        AgentRole::Ego => ("ego", EGO_RGBA),
        AgentRole::Object => ("object", OBJECT_RGBA),
        AgentRole::Other => ("others", OTHERS_RGBA),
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

/// Logs one rollout at `base` from `start_s` on `sim_time`; returns the view bounds of its
/// pair (the paths they drove) and the first replan's plans.
fn log_rollout(
    stream: &RecordingStream,
    base: &str,
    start_s: f64,
    rollout: &Rollout,
) -> LogResult<Option<ViewBounds>> {
    let h = &rollout.history;
    let times_s: Vec<f64> = h.frames.iter().map(|f| f.time_s).collect();
    // The plan being executed at each frame: the last replan at or before it.
    let executed = |step: usize| {
        h.replans
            .iter()
            .take_while(|r| r.step <= step)
            .last()
            .map(|r| r.executed)
    };
    for role in [AgentRole::Ego, AgentRole::Object, AgentRole::Other] {
        let (part, rgba) = agent_style(role);
        let members: Vec<usize> = (0..h.agents.len())
            .filter(|&i| h.agents[i].role == role)
            .collect();
        let rows: Vec<Vec<BoxShape>> = h
            .frames
            .iter()
            .map(|f| {
                members
                    .iter()
                    .filter_map(|&i| {
                        let p = f.poses.get(i).copied().flatten()?;
                        let a = &h.agents[i];
                        let label = match role {
                            AgentRole::Ego => {
                                Some(executed(f.step).map_or("ego".into(), |label| {
                                    format!("ego: {}", short_label(label))
                                }))
                            }
                            AgentRole::Object => Some("object".into()),
                            AgentRole::Other => None,
                        };
                        Some(BoxShape {
                            outline_m: box_outline_m(p.xy_m, p.heading_rad, a.length_m, a.width_m),
                            rgba,
                            label,
                        })
                    })
                    .collect()
            })
            .collect();
        log_box_rows(
            stream,
            &format!("{base}/agents/{part}/box"),
            start_s,
            &times_s,
            &rows,
        )?;
    }
    let (strips, colours): (Vec<Vec<[f32; 2]>>, Vec<rerun::Color>) = [0, 1]
        .into_iter()
        .filter(|&i| i < h.agents.len())
        .flat_map(|i| {
            let rgba = agent_style(h.agents[i].role).1;
            track_strips(h, i)
                .into_iter()
                .map(move |s| (s, color(rgba)))
        })
        .unzip();
    stream.log_static(
        format!("{base}/agents/tracks"),
        &LineStrips2D::new(strips)
            .with_colors(colours)
            .with_radii([0.08])
            .with_draw_order(PATH_ORDER),
    )?;
    for replan in &h.replans {
        let time_s = h
            .frames
            .get(replan.step)
            .map_or(replan.step as f64 * f64::from(h.step_s), |f| f.time_s);
        stream.set_duration_secs(SIM_TIME_TIMELINE, sim_time_s(start_s + time_s));
        for (k, name) in replan.labels.iter().enumerate() {
            let chosen = k == replan.chosen;
            let rgb = candidate_rgb(name);
            let plan: Vec<[f32; 2]> = replan.plans[k].xy_m.iter().map(|&p| view_xy(p)).collect();
            let label = format!("{} u={:.1}", short_label(name), replan.utilities[k]);
            stream.log(
                format!("{base}/plans/{name}"),
                &LineStrips2D::new([plan])
                    .with_colors([rgba(rgb, if chosen { 255 } else { 150 })])
                    .with_radii([if chosen { 0.35 } else { 0.12 }])
                    .with_labels([label])
                    .with_show_labels(false)
                    .with_draw_order(PATH_ORDER),
            )?;
            if let Some(forecasts) = &replan.forecasts {
                let f = &forecasts[k];
                let samples = [Samples {
                    xy_m: f.samples(),
                    weights: f.weights(),
                    rgb,
                }];
                stream.log(format!("{base}/forecast/{name}"), &samples_strips(&samples))?;
            }
        }
    }
    stream.reset_time();
    let pair = [0, 1].into_iter().flat_map(|i| {
        h.frames
            .iter()
            .filter_map(move |f| f.poses.get(i).copied().flatten())
            .map(|p| view_xy(p.xy_m))
    });
    let plans = h.replans.first().into_iter().flat_map(|r| {
        r.plans
            .iter()
            .flat_map(|p| p.xy_m.iter().map(|&q| view_xy(q)))
    });
    Ok(ViewBounds::around(pair.chain(plans)))
}

/// Markdown summary of a case's rollouts: its window on `sim_time`, one row per predictor.
fn summary(case_id: &str, rollouts: &[(String, Rollout)], window_s: [f64; 2]) -> String {
    let mut text = format!(
        "**{case_id}**, closed loop, on `sim_time` {:.0}-{:.0} s\n\n| predictor | collision | min dist (m) | min TTC (s) | ego progress (m) | plans chosen |\n|---|---|---|---|---|---|\n",
        window_s[0], window_s[1]
    );
    for (name, r) in rollouts {
        let m = &r.metrics;
        let chosen: Vec<&str> = m.chosen.iter().map(|label| short_label(label)).collect();
        text.push_str(&format!(
            "| {name} | {} | {:.2} | {} | {:.1} | {} |\n",
            m.collision.as_ref().map_or("none".to_string(), |c| format!(
                "{} at {:.1} s",
                c.with, c.time_s
            )),
            m.min_distance_m,
            m.min_ttc_s.map_or("-".into(), |t| format!("{t:.2}")),
            m.ego_progress_m,
            chosen.join(" ")
        ));
    }
    text
}
/// Colour of the PDM planner's proposals other than its stops.
const PROPOSAL_RGB: [u8; 3] = [86, 180, 233];

/// The colour of a candidate: the paper's plans by class, the PDM planner's stops like the
/// conservative plan and its other proposals in one colour.
fn candidate_rgb(label: &str) -> [u8; 3] {
    match PlanKind::ALL.iter().position(|k| k.name() == label) {
        Some(i) => PLAN_RGB[i],
        None if label.starts_with("stop") => PLAN_RGB[0],
        None => PROPOSAL_RGB,
    }
}

/// A candidate's short label: the paper's plans as [`plan_label`] writes them, the PDM
/// planner's proposals as they are named.
fn short_label(label: &str) -> &str {
    PlanKind::ALL
        .iter()
        .find(|k| k.name() == label)
        .map_or(label, |k| plan_label(*k))
}
