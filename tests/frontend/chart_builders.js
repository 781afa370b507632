// Evaluated in the page by test_chart_builders_are_pure_data_to_figure_functions.
async () => {
  const charts = await import("/js/charts.js");
  const dom = await import("/js/dom.js");
  const gens = [0, 1, 2].map((i) => ({
    index: i, frames_total: 100 * (i + 1), fitness_max: 10 + i, fitness_mean: 5 + i,
    fitness_median: 4 + i, elite_validation_mean: 8 + i, elite_validation_std: 1,
    created_at: `2026-01-01T00:00:0${i}Z`, evaluation_wall_s: 1, validation_wall_s: 0.5,
    decode_wall_s: 0.1, summary: { min: 0, q05: 1, q25: 2, median: 4, q75: 6, q95: 9, max: 10 },
    layer_scales: {}, frames_evaluation: 60 * (i + 1), frames_validation: 40,
  }));
  const curve = charts.learningCurve(gens, { x: "generations" });
  const ext = charts.extension(charts.learningCurve(gens.slice(2), { x: "generations" }));
  const wall = charts.learningCurve(gens, { x: "wall", start: Date.parse("2026-01-01T00:00:00Z") });
  const long = Array.from({ length: charts.BAR_LIMIT + 1 }, (_, i) => ({ ...gens[0], index: i }));
  const types = (figure) => figure.data.map((t) => `${t.type}:${t.stackgroup || ""}`);
  const negative = gens.map((g) => ({ ...g, elite_validation_mean: -1000 + 450 * g.index,
    fitness_max: -9, fitness_mean: -99, fitness_median: -999,
    summary: { min: -5000, q05: -4000, q25: -3000, median: -999, q75: -10, q95: 0, max: 5 } }));
  const signed = charts.learningCurve(negative, { x: "generations", logY: true });
  const signedExt = charts.extension(charts.learningCurve(negative.slice(2), { logY: true }));
  const signedFan = charts.fitnessFan(negative, { logY: true });
  const smooth = charts.learningCurve(gens, { x: "generations", smoothing: 0.5 });
  const round6 = (ys) => ys.map((v) => (v === null ? null : Number(v.toFixed(6))));
  return {
    timingShort: types(charts.timingBreakdown(gens)),
    timingLong: types(charts.timingBreakdown(long)),
    framesShort: types(charts.framesSplit(gens)), framesLong: types(charts.framesSplit(long)),
    framesY: charts.framesSplit(gens).data.map((t) => t.y),
    traces: curve.data.length, elite: curve.data[charts.ELITE_TRACE].y, upper: curve.data[0].y,
    extX: ext.update.x, extTraces: ext.traces, wallX: wall.data[charts.ELITE_TRACE].x,
    spark: charts.sparklinePath([1, 2, 3], 10, 10), fan: charts.fitnessFan(gens).data.length,
    symlog: [-999, -9, 0, 9, 999].map((v) => Number(charts.symlog(v).toFixed(6))),
    signedElite: signed.data[charts.ELITE_TRACE].y.map((v) => Number(v.toFixed(6))),
    signedRaw: signed.data[charts.ELITE_TRACE].customdata,
    signedAxis: [signed.layout.yaxis.type, signed.layout.yaxis.title.text,
      signed.layout.yaxis.ticktext.includes("-1000")],
    signedExtCustom: signedExt.update.customdata[charts.ELITE_TRACE],
    ticks: [[-9, 9], [-100, 50], [-999, 300]].map((ys) => charts.symlogTicks(ys).ticktext
      .filter((t) => ["-1000", "-100", "-10", "-2", "-1", "0", "1", "2", "5", "10"].includes(t)).join(" ")),
    signedFanMedian: signedFan.data[6].y.map((v) => Number(v.toFixed(6))),
    signedFanAxis: signedFan.layout.yaxis.title.text,
    plainExtKeys: Object.keys(ext.update),
    ema: round6(charts.ema([1, 2, 3, null, 4], 0.5)), emaOff: charts.ema([1, 2], 0),
    smoothElite: round6(smooth.data[charts.ELITE_TRACE].y), smoothAxis: smooth.layout.yaxis.title.text,
    nticks: [charts.fitnessFan(gens).layout.xaxis.nticks, charts.framesSplit(gens).layout.xaxis.nticks,
      charts.generationAxis(1).nticks, charts.generationAxis(500).nticks],
    framesXTitle: charts.learningCurve(gens).layout.xaxis.title.text,
    fmt: [dom.fmtNumber(-0.004, 2), dom.fmtNumber(-0.05, 2), dom.fmtNumber(0, 1), dom.fmtNumber(-0, 3)],
    profile: ((f) => [f.data.map((t) => [t.name, t.line.shape, t.y]), f.layout.yaxis.title.text])(
      charts.profileChart({ profile: { taus: [0, 0.5, 1], groups: { a: [1, 0.5, 0], b: [1, 1, 0.5] } } },
        "All", "normalised score τ")),
    bandsTitle: charts.compareBands({ curves: { frames: [1, 2], ci_level: 0.95, ci_method: "t",
      groups: { a: { runs: 1, mean: [1, 2], ci_low: null, ci_high: null } } } }).layout.title.text,
  };
}
