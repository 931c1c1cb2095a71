//! The outputs of a run: the CSV and the summaries' text.

use super::*;

/// Writes the CSV: header `t,x,y,psi,u,v,r`, one row per sample (shortest round-trip decimals).
pub fn write_csv<W: Write>(mut w: W, samples: &[Sample]) -> io::Result<()> {
    writeln!(w, "t,x,y,psi,u,v,r")?;
    for s in samples {
        let (p, v) = (s.state.pose, s.state.twist);
        writeln!(
            w,
            "{},{},{},{},{},{},{}",
            s.t, p.x, p.y, p.psi, v.u, v.v, v.r
        )?;
    }
    w.flush()
}

fn dist(x: Option<f64>, length: Option<f64>) -> String {
    match (x, length) {
        (Some(x), Some(l)) => format!("{x:.1} m ({:.2} L_pp)", x / l),
        (Some(x), None) => format!("{x:.3} m"),
        (None, _) => "not reached".to_string(),
    }
}

fn secs(t: Option<f64>) -> String {
    t.map_or_else(|| "not reached".to_string(), |t| format!("{t:.1} s"))
}

impl fmt::Display for TurningSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let l = self.length;
        writeln!(f, "turning circle, rudder {:+} deg", self.angle_deg)?;
        writeln!(f, "  advance            {}", dist(self.advance, l))?;
        writeln!(f, "  transfer           {}", dist(self.transfer, l))?;
        writeln!(
            f,
            "  tactical diameter  {}",
            dist(self.tactical_diameter, l)
        )?;
        writeln!(f, "  steady diameter    {}", dist(self.steady_diameter, l))?;
        writeln!(f, "  time to 90 deg     {}", secs(self.t90))?;
        writeln!(f, "  time to 180 deg    {}", secs(self.t180))?;
        writeln!(
            f,
            "  final speed        {:.3} m/s, yaw rate {:.3} deg/s",
            self.final_speed,
            self.final_r.to_degrees()
        )
    }
}

impl fmt::Display for ZigZagSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let deg =
            |x: Option<f64>| x.map_or_else(|| "not reached".to_string(), |x| format!("{x:.2} deg"));
        writeln!(f, "zig-zag {:+}/{}", self.angle_deg, self.check_deg)?;
        writeln!(
            f,
            "  time to 1st heading check  {}",
            secs(self.t_first_check)
        )?;
        let names = ["1st", "2nd", "3rd"];
        for ((name, o), t) in names.iter().zip(self.overshoots).zip(self.t_overshoots) {
            writeln!(
                f,
                "  {name} overshoot angle       {} (at {})",
                deg(o),
                secs(t)
            )?;
        }
        Ok(())
    }
}

impl fmt::Display for Summary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Summary::Fixed(s) => {
                let (p, v) = (s.state.pose, s.state.twist);
                writeln!(
                    f,
                    "end t={} s: x={} m, y={} m, psi={} rad, u={} m/s, v={} m/s, r={} rad/s",
                    s.t, p.x, p.y, p.psi, v.u, v.v, v.r
                )
            }
            Summary::Turning(t) => t.fmt(f),
            Summary::ZigZag(z) => z.fmt(f),
        }
    }
}
