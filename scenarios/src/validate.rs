//! Consistency checks every scenario passes before tipsim uses it, whatever its source.

use crate::model::{MapFeatureKind, ObjectState, Point3, Scenario};

/// What is wrong with a decoded scenario.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScenarioProblem {
    /// The scenario id is empty.
    #[error("scenario has no id")]
    MissingId,
    /// No timestamps, so no steps.
    #[error("scenario has no timestamps")]
    NoTimestamps,
    /// Timestamps are NaN or do not increase.
    #[error("timestamp {step} ({value_s} s) does not increase on the previous one")]
    TimestampsNotIncreasing {
        /// Step of the offending timestamp.
        step: usize,
        /// Its value, s.
        value_s: f64,
    },
    /// A field holds an index outside its range (or a negative one).
    #[error("{field} = {value} is outside 0..{len}")]
    IndexOutOfRange {
        /// Field name, as in the proto.
        field: &'static str,
        /// The stored value.
        value: i64,
        /// Exclusive upper bound.
        len: usize,
    },
    /// A track's number of states differs from the number of timestamps.
    #[error("track {track} (id {id}) has {states} states but there are {timestamps} timestamps")]
    StateCount {
        /// Track index.
        track: usize,
        /// Track id.
        id: i32,
        /// Its number of states.
        states: usize,
        /// Number of timestamps.
        timestamps: usize,
    },
    /// Two tracks share an id.
    #[error("tracks {first} and {second} share id {id}")]
    DuplicateTrackId {
        /// First track index.
        first: usize,
        /// Second track index.
        second: usize,
        /// The shared id.
        id: i32,
    },
    /// A valid state holds a NaN or infinite value.
    #[error("track {track} (id {id}) step {step}: valid state holds a non-finite {field}")]
    NonFiniteState {
        /// Track index.
        track: usize,
        /// Track id.
        id: i32,
        /// Step.
        step: usize,
        /// Which value.
        field: &'static str,
    },
    /// An object of interest names no track.
    #[error("objects_of_interest names track id {id}, which no track has")]
    UnknownObjectOfInterest {
        /// The id.
        id: i32,
    },
    /// The dynamic map states are neither one per timestamp nor absent.
    #[error("{states} dynamic map states for {timestamps} timestamps")]
    DynamicStateCount {
        /// Number of dynamic map states.
        states: usize,
        /// Number of timestamps.
        timestamps: usize,
    },
    /// A map feature holds a non-finite coordinate.
    #[error("map feature {feature} (id {id}, {kind}) holds a non-finite coordinate")]
    NonFiniteMapPoint {
        /// Feature index.
        feature: usize,
        /// Feature id.
        id: i64,
        /// Feature kind.
        kind: &'static str,
    },
    /// A map feature carries no data of a known kind.
    #[error("map feature {feature} (id {id}) has no feature data of a known kind")]
    EmptyMapFeature {
        /// Feature index.
        feature: usize,
        /// Feature id.
        id: i64,
    },
    /// An enum field holds a number the schema does not define.
    #[error("{field} holds {value}, which is not a known value")]
    UnknownEnumValue {
        /// Where, e.g. `tracks[3].object_type`.
        field: String,
        /// The number.
        value: i32,
    },
}

/// A scenario's step layout is not WOMD's.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "scenario has {steps} steps with current index {current}; expected {want_steps} with {want_current}"
)]
pub struct LayoutMismatch {
    /// Steps found.
    pub steps: usize,
    /// Current index found.
    pub current: usize,
    /// Steps wanted.
    pub want_steps: usize,
    /// Current index wanted.
    pub want_current: usize,
}

/// Whether every coordinate of `p` is finite.
pub(crate) fn finite(p: &Point3) -> bool {
    p.iter().all(|v| v.is_finite())
}

/// The first of a valid state's values (in the order centre, heading, velocity, size) that
/// is NaN or infinite, if any: what [`ScenarioProblem::NonFiniteState`] names.
#[inline]
pub(crate) fn non_finite_field(state: &ObjectState) -> Option<&'static str> {
    if !finite(&state.center_m) {
        Some("center")
    } else if !state.heading_rad.is_finite() {
        Some("heading")
    } else if !(state.velocity_mps.iter().all(|v| v.is_finite())) {
        Some("velocity")
    } else if ![state.length_m, state.width_m, state.height_m]
        .iter()
        .all(|v| v.is_finite())
    {
        Some("size")
    } else {
        None
    }
}

/// Checks of [`Scenario::validate`] that a decoder has already made in its own pass over the
/// values, so that validation does not read them all a second time. Each is true only when
/// the check passed; false (the default) leaves it to validation.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(crate) struct Checked {
    /// Every valid state's values are finite ([`non_finite_field`] of each is `None`).
    pub valid_states_finite: bool,
    /// Every point of every polyline and polygon (stop-sign positions aside) is finite.
    pub polylines_finite: bool,
}

fn check_index(field: &'static str, value: usize, len: usize) -> Result<(), ScenarioProblem> {
    if value < len {
        Ok(())
    } else {
        Err(ScenarioProblem::IndexOutOfRange {
            field,
            value: value as i64,
            len,
        })
    }
}

impl Scenario {
    /// Checks the invariants the rest of tipsim relies on: an id, increasing timestamps, one
    /// state per timestamp in every track, indices in range, unique track ids, objects of
    /// interest that exist, finite values wherever a state is valid and in the map.
    pub fn validate(&self) -> Result<(), ScenarioProblem> {
        self.validate_after(Checked::default())
    }

    /// [`Scenario::validate`] but for the checks in `checked`, which passed already: the
    /// same outcome, the same problem first.
    pub(crate) fn validate_after(&self, checked: Checked) -> Result<(), ScenarioProblem> {
        if self.id.is_empty() {
            return Err(ScenarioProblem::MissingId);
        }
        let steps = self.timestamps_s.len();
        if steps == 0 {
            return Err(ScenarioProblem::NoTimestamps);
        }
        for (step, pair) in self.timestamps_s.windows(2).enumerate() {
            // A NaN on either side is incomparable, so it fails too.
            if pair[1].partial_cmp(&pair[0]) != Some(std::cmp::Ordering::Greater) {
                return Err(ScenarioProblem::TimestampsNotIncreasing {
                    step: step + 1,
                    value_s: pair[1],
                });
            }
        }
        check_index("current_time_index", self.current_time_index, steps)?;
        check_index("sdc_track_index", self.sdc_track_index, self.tracks.len())?;
        for required in &self.tracks_to_predict {
            check_index(
                "tracks_to_predict.track_index",
                required.track_index,
                self.tracks.len(),
            )?;
        }
        self.validate_tracks(steps, checked.valid_states_finite)?;
        for &id in &self.objects_of_interest {
            if self.track_index(id).is_none() {
                return Err(ScenarioProblem::UnknownObjectOfInterest { id });
            }
        }
        let dynamic = self.dynamic_map_states.len();
        if dynamic != 0 && dynamic != steps {
            return Err(ScenarioProblem::DynamicStateCount {
                states: dynamic,
                timestamps: steps,
            });
        }
        for (index, feature) in self.map.features.iter().enumerate() {
            let polyline = !matches!(feature.kind, MapFeatureKind::StopSign { .. });
            let known_finite = polyline && checked.polylines_finite;
            if !known_finite && !feature.kind.points_m().iter().all(finite) {
                return Err(ScenarioProblem::NonFiniteMapPoint {
                    feature: index,
                    id: feature.id,
                    kind: feature.kind.name(),
                });
            }
            if let MapFeatureKind::Lane(lane) = &feature.kind
                && !lane.speed_limit_mph.is_finite()
            {
                return Err(ScenarioProblem::NonFiniteMapPoint {
                    feature: index,
                    id: feature.id,
                    kind: "lane speed limit",
                });
            }
        }
        Ok(())
    }

    fn validate_tracks(&self, steps: usize, states_finite: bool) -> Result<(), ScenarioProblem> {
        let mut ids: Vec<(i32, usize)> = Vec::with_capacity(self.tracks.len());
        for (index, track) in self.tracks.iter().enumerate() {
            if track.states.len() != steps {
                return Err(ScenarioProblem::StateCount {
                    track: index,
                    id: track.id,
                    states: track.states.len(),
                    timestamps: steps,
                });
            }
            let states = if states_finite {
                &[][..]
            } else {
                &track.states[..]
            };
            for (step, state) in states.iter().enumerate() {
                if !state.valid {
                    continue;
                }
                if let Some(field) = non_finite_field(state) {
                    return Err(ScenarioProblem::NonFiniteState {
                        track: index,
                        id: track.id,
                        step,
                        field,
                    });
                }
            }
            ids.push((track.id, index));
        }
        ids.sort_unstable();
        for pair in ids.windows(2) {
            if pair[0].0 == pair[1].0 {
                return Err(ScenarioProblem::DuplicateTrackId {
                    first: pair[0].1,
                    second: pair[1].1,
                    id: pair[0].0,
                });
            }
        }
        Ok(())
    }

    /// Checks the step layout against the one a consumer needs (WOMD: 91 steps, current 10).
    pub fn expect_layout(&self, steps: usize, current: usize) -> Result<(), LayoutMismatch> {
        if self.timestamps_s.len() == steps && self.current_time_index == current {
            Ok(())
        } else {
            Err(LayoutMismatch {
                steps: self.timestamps_s.len(),
                current: self.current_time_index,
                want_steps: steps,
                want_current: current,
            })
        }
    }
}
