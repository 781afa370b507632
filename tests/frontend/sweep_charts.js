// Evaluated in the page by test_sweep_chart_builders_are_pure_data_to_figure_functions.
async () => {
  const charts = await import("/js/sweep_charts.js");
  const point = (index, values, mean, low, high, scores) => ({ index, values, mean, ci_low: low,
    ci_high: high, group: `g${index}`, runs: scores.map((s, i) => ({ id: 10 * index + i, seed: i, score: s })) });
  const sweep = { scoring: { ci_level: 0.95, score: "test" }, points: [
    point(0, { sigma: 0.001, form: "linear" }, 2, 1, 4, [1, 3]),
    point(1, { sigma: 0.1, form: "linear" }, 5, null, null, [5]),
    point(2, { sigma: 0.001, form: "relu" }, null, null, null, [null]),
  ] };
  const sigma = charts.scoreByField(sweep, "sigma");
  const form = charts.scoreByField(sweep, "form");
  const par = charts.sweepParcoords(sweep, ["sigma", "form"]);
  return {
    axes: [charts.fieldAxis([0.1, 0.001, 0.1]), charts.fieldAxis([4, 8]), charts.fieldAxis(["b", "a", "b"])],
    sigmaAxis: sigma.layout.xaxis.type, dots: sigma.data[0].y, means: sigma.data[1].y,
    up: sigma.data[1].error_y.array, down: sigma.data[1].error_y.arrayminus,
    formX: form.data[1].x, formTicks: form.layout.xaxis.ticktext,
    dims: par.figure.data[0].dimensions.map((d) => [d.label, d.values]), left: par.left,
  };
}
