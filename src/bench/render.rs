//! `springid bench`'s report as lines a person reads.

use super::BenchReport;

impl BenchReport {
    /// The timings as lines a person reads (`springid bench` without `--json`).
    pub fn render_text(&self) -> String {
        let mut out = format!(
            "springid bench: {} threads, load average {} (times scale with the machine's load)\n\nsimulation\n",
            self.machine_threads,
            self.load_average_1min
                .map_or("unknown".to_string(), |l| format!("{l:.2}"))
        );
        for s in &self.simulation {
            out.push_str(&format!(
                "  {:9.2} ms median of {:>3}  x{:.2} of plain  {} steps ({} rejected), {} rhs evals  {}\n",
                s.median_ms, s.repeats, s.ratio_to_plain, s.steps, s.rejected, s.rhs_evals, s.case
            ));
        }
        out.push_str("\nfits\n");
        for f in &self.fit {
            out.push_str(&format!(
                "  {:9.1} ms median of {:>3} on {} thread(s); x{:.2} of {} ({:.1} ms); bar x{} on {}: {}; {} iterations, {} evaluations ({} failed), reduced chi-square {:.3}, {}\n    {}\n",
                f.median_ms,
                f.repeats,
                f.threads,
                f.ratio,
                f.reference,
                f.reference_ms,
                f.bar,
                f.bar_on,
                if f.meets_bar { "met" } else { "NOT met" },
                f.iterations,
                f.evaluations,
                f.failed_evaluations,
                f.reduced_chi_square,
                if f.converged { "converged" } else { "NOT converged" },
                f.case
            ));
            for r in f.realisations.iter().flatten() {
                out.push_str(&format!(
                    "      seed {}: {:.1} ms, {} iterations, {} ({})\n",
                    r.seed,
                    r.ms,
                    r.iterations,
                    if r.converged {
                        "converged"
                    } else {
                        "NOT converged"
                    },
                    r.termination
                ));
            }
        }
        let j = &self.joint_scaling;
        out.push_str(&format!(
            "  joint fit on 1 thread {:.1} ms: work x{:.2} of the single-run fit, second thread speeds it up x{:.2}\n",
            j.joint_one_thread_ms, j.work_ratio, j.parallel_speedup
        ));
        if let Some(b) = &self.bootstrap {
            out.push_str(&format!(
                "\nbootstrap\n  {:.1} s for {} replicates ({} converged) on {} threads; bar {} s: {}; {:.2} single fits per replicate\n    {}\n",
                b.seconds,
                b.replicates,
                b.converged,
                b.threads,
                b.bar_s,
                if b.meets_bar { "met" } else { "NOT met" },
                b.per_replicate_over_single_fit,
                b.case
            ));
        }
        if let Some(m) = &self.multistart {
            out.push_str(&format!(
                "\nmulti-start\n  {} of {} starts reached the optimum ({}; seed {}); median {:.2} s, longest {:.2} s per fit, {:.1} s wall on {} threads\n",
                m.reached,
                m.starts,
                m.distribution,
                m.seed,
                m.median_seconds_per_fit,
                m.max_seconds_per_fit,
                m.wall_seconds,
                m.threads
            ));
            for o in m.outcomes.iter().filter(|o| !o.reached) {
                out.push_str(&format!(
                    "  missed: start {:?} ended {:.1} standard errors away ({})\n",
                    o.start,
                    o.max_se_distance,
                    o.ending()
                ));
            }
        }
        if let Some(i) = &self.investigate {
            out.push_str(&format!(
                "\ninvestigate {}\n  {:.2} s median of {} (range {:.2}-{:.2} s; the loop alone {:.2} s); bar {} s: {}\n  chose {} in {} steps; {} fits ({} warm-started from a neighbour in the hierarchy; {} screening fits, {} candidates fitted in full)\n  integrator work of the loop: {:.3e} component evaluations (the same on any machine load)\n",
                i.dataset,
                i.median_s,
                i.repeats,
                i.range_s[0],
                i.range_s[1],
                i.loop_median_s,
                i.bar_s,
                if i.meets_bar { "met" } else { "NOT met" },
                i.chosen.as_deref().unwrap_or("no model"),
                i.steps,
                i.work.fits,
                i.work.warm_started,
                i.work.screening_fits,
                i.work.candidate_fits,
                i.integrator_work as f64,
            ));
            if let (Some(f), Some(n)) = (i.final_model_fit_s, i.single_fits) {
                out.push_str(&format!(
                    "  one judged fit of the chosen model from the seeds: {f:.2} s median; the investigation costs {n:.1} of them; bar {}: {}\n",
                    i.single_fits_bar,
                    if n <= i.single_fits_bar { "met" } else { "NOT met" },
                ));
            }
        }
        out
    }
}
