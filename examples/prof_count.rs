use irs_uav::backend::cpu::CpuKernels;
use irs_uav::backend::{Kernels, PhaseOutcome, PhaseSettings, PhaseTask};
use irs_uav::model::{Gains, Links};
use irs_uav::{Scenario, SolveOptions, solve};
use std::sync::Mutex;
use std::time::Instant;

struct Count {
    inner: CpuKernels,
    calls: Mutex<(usize, usize, u64, usize, f64, f64)>,
}
impl Kernels for Count {
    fn name(&self) -> String {
        "count".into()
    }
    fn channel_gains(&self, l: &Links, p: &[[f64; 3]], ph: &[Vec<f64>]) -> irs_uav::Result<Gains> {
        let t = Instant::now();
        let r = self.inner.channel_gains(l, p, ph);
        let mut c = self.calls.lock().unwrap();
        c.3 += p.len();
        c.5 += t.elapsed().as_secs_f64();
        r
    }
    fn phase_mm(
        &self,
        l: &Links,
        t: &[PhaseTask],
        s: &PhaseSettings,
    ) -> irs_uav::Result<Vec<PhaseOutcome>> {
        let st = Instant::now();
        let r = self.inner.phase_mm(l, t, s)?;
        let mut c = self.calls.lock().unwrap();
        if std::env::var("SEQ").is_ok() {
            eprint!(
                "{}:{} ",
                t.len(),
                r.iter().map(|o| o.iterations as u64).sum::<u64>()
            );
        }
        c.0 += 1;
        c.1 += t.len();
        c.2 += r.iter().map(|o| o.iterations as u64).sum::<u64>();
        c.4 += st.elapsed().as_secs_f64();
        Ok(r)
    }
}
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let s = if let Some(mn) = args[1].strip_prefix("m") {
        let (m, n) = mn.split_once('n').unwrap();
        irs_uav::bench::solves::scenario(m.parse().unwrap(), n.parse().unwrap()).unwrap()
    } else {
        Scenario::load(&args[1], std::path::Path::new("")).unwrap()
    };
    let s = if args.len() > 2 && args[2] == "noirs" {
        s.without_irs()
    } else {
        s
    };
    let k = Count {
        inner: CpuKernels,
        calls: Mutex::new((0, 0, 0, 0, 0.0, 0.0)),
    };
    let mut o = SolveOptions::default();
    if let Ok(m) = std::env::var("PM") {
        o.phase.method = m.parse().unwrap();
    }
    let t = Instant::now();
    let sol = solve(&s, &k, &o).unwrap();
    let c = k.calls.lock().unwrap();
    println!(
        "ee {:.6} wall {:.3}s iters {} phase_calls {} tasks {} mm_iters {} phase_s {:.3} gain_slots {} gain_s {:.3}",
        sol.metrics.energy_efficiency_bits_per_j / 1e3,
        t.elapsed().as_secs_f64(),
        sol.history.len(),
        c.0,
        c.1,
        c.2,
        c.4,
        c.3,
        c.5
    );
    for h in &sol.history {
        println!(
            "  {} {:.6} {:?}",
            h.iteration,
            h.energy_efficiency_bits_per_j / 1e3,
            h.accepted
        );
    }
}
