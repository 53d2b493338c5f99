//! The per-slot quantities the solve pictures draw, and the colour of each device.

use plotters::style::RGBColor;

use crate::backend::cpu::channel_gain;
use crate::model::Links;
use crate::solve::Solution;

/// At most this many slots are drawn; above it every `stride`-th slot is.
const MAX_DRAWN_SLOTS: usize = 4000;

/// Device colours (Tableau 10 with its grey replaced by navy); device k gets `k % 10`.
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(0, 0, 128),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];
/// Colour of a slot with no valid device scheduled.
const UNSCHEDULED: RGBColor = RGBColor(170, 170, 170);

/// The per-slot quantities of the drawn slots (all of them up to [`MAX_DRAWN_SLOTS`]).
pub(super) struct SlotSeries {
    /// N, the number of slots.
    pub(super) slots: usize,
    /// Every `stride`-th slot is drawn.
    pub(super) stride: usize,
    /// The drawn slot indices.
    pub(super) drawn: Vec<usize>,
    /// The scheduled device of each drawn slot (None: no valid device).
    pub(super) device: Vec<Option<usize>>,
    pub(super) speed_mps: Vec<f64>,
    pub(super) sinr_db: Vec<f64>,
    pub(super) sinr_clamped: Vec<bool>,
    pub(super) mbit: Vec<f64>,
    pub(super) power_dbm: Vec<f64>,
    pub(super) power_clamped: Vec<bool>,
}

impl SlotSeries {
    pub(super) fn new(solution: &Solution) -> SlotSeries {
        let d = &solution.design;
        let scenario = &solution.scenario;
        let slots = d.schedule.len().min(d.trajectory.len().saturating_sub(1));
        let stride = slots.div_ceil(MAX_DRAWN_SLOTS).max(1);
        let drawn: Vec<usize> = (0..slots).step_by(stride).collect();
        let device: Vec<Option<usize>> = drawn
            .iter()
            .map(|&n| Some(d.schedule[n]).filter(|&k| k < d.power_w.len()))
            .collect();
        let speed_mps = drawn
            .iter()
            .map(|&n| {
                crate::geometry::distance(&d.trajectory[n], &d.trajectory[n + 1]) / scenario.slot_s
            })
            .collect();
        let power_w: Vec<f64> = drawn
            .iter()
            .zip(&device)
            .map(|(&n, k)| k.map_or(0.0, |k| d.power_w[k][n]))
            .collect();
        let sinr = slot_sinr(solution, &drawn, &device, &power_w);
        let mbit = sinr
            .iter()
            .map(|&s| crate::model::metrics::slot_bits(scenario, s) / 1e6)
            .collect();
        let (sinr_db, sinr_clamped) = clamp_db(sinr.iter().map(|&s| 10.0 * s.log10()).collect());
        let (power_dbm, power_clamped) =
            clamp_db(power_w.iter().map(|&p| 10.0 * (p * 1e3).log10()).collect());
        SlotSeries {
            slots,
            stride,
            drawn,
            device,
            speed_mps,
            sinr_db,
            sinr_clamped,
            mbit,
            power_dbm,
            power_clamped,
        }
    }

    /// The x position (slot axis) of the middle of drawn slot `i`.
    pub(super) fn mid(&self, i: usize) -> f64 {
        self.drawn[i] as f64 + 0.5 * self.stride as f64
    }
}

/// The exact f64 SINR of the scheduled device in each of `drawn` slots (0 where none is),
/// from the f64 channel-gain kernel the solver reports with.
fn slot_sinr(
    solution: &Solution,
    drawn: &[usize],
    device: &[Option<usize>],
    power_w: &[f64],
) -> Vec<f64> {
    let d = &solution.design;
    let links = Links::new(&solution.scenario);
    if let Some(eval) = solution.active_evaluation(&solution.scenario, &links) {
        // An active design's SINR: its amplitudes and the elements' noise, as its metrics.
        let sinr = eval.sinr;
        return drawn
            .iter()
            .zip(device)
            .map(|(&n, k)| if k.is_some() { sinr[n] } else { 0.0 })
            .collect();
    }
    let positions: Vec<[f64; 3]> = drawn.iter().map(|&n| d.trajectory[n + 1]).collect();
    let phases: Vec<Vec<f64>> = drawn
        .iter()
        .map(|&n| d.irs_phases_rad.get(n).cloned().unwrap_or_default())
        .collect();
    let gains = channel_gain::channel_gains(&links, &positions, &phases);
    device
        .iter()
        .zip(power_w)
        .enumerate()
        .map(|(i, (k, &p))| match *k {
            Some(k) => gains.sinr(&links, p, k, i),
            None => 0.0,
        })
        .collect()
}

/// dB values with the non-finite ones (a zero SINR or power) replaced by a floor 10 dB below
/// the lowest finite one; the flags mark the replaced values.
fn clamp_db(values: Vec<f64>) -> (Vec<f64>, Vec<bool>) {
    let lowest = values
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(f64::INFINITY, f64::min);
    let floor = if lowest.is_finite() {
        lowest - 10.0
    } else {
        -100.0
    };
    let clamped: Vec<bool> = values.iter().map(|v| !v.is_finite()).collect();
    let values = values
        .into_iter()
        .map(|v| if v.is_finite() { v } else { floor })
        .collect();
    (values, clamped)
}

/// The colour of `device` (grey for none).
pub(super) fn device_color(device: Option<usize>) -> RGBColor {
    device.map_or(UNSCHEDULED, |k| PALETTE[k % PALETTE.len()])
}

/// One legend entry per device colour: the colour and the devices that wear it.
pub(super) fn legend_entries(
    devices: usize,
    scheduled: &[Option<usize>],
) -> Vec<(RGBColor, String)> {
    let mut entries: Vec<(RGBColor, String)> = (0..devices.min(PALETTE.len()))
        .map(|c| {
            let names: Vec<String> = (c..devices)
                .step_by(PALETTE.len())
                .take(3)
                .map(|k| format!("D{k}"))
                .collect();
            let more = if devices > c + 3 * PALETTE.len() {
                ", …"
            } else {
                ""
            };
            let never = if devices <= PALETTE.len() && !scheduled.contains(&Some(c)) {
                " (never scheduled)"
            } else {
                ""
            };
            (PALETTE[c], format!("{}{more}{never}", names.join(", ")))
        })
        .collect();
    if scheduled.iter().any(Option::is_none) {
        entries.push((UNSCHEDULED, "none".into()));
    }
    entries
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clamp_db_floors_zeros_below_the_lowest() {
        let (v, c) = clamp_db(vec![f64::NEG_INFINITY, -3.0, 5.0]);
        assert_eq!(v, vec![-13.0, -3.0, 5.0]);
        assert_eq!(c, vec![true, false, false]);
    }
}
