// The fields in which runs' configs differ: pure data in, rows out (the compare page draws them).
// A config is nested (env.id, hyper.sigma_z, ...): it is flattened to dotted keys, and a field a
// run's config lacks (an older run's) reads as "–", never as a default guessed here.

function flatten(value, prefix, out) {
  if (value && typeof value === "object" && !Array.isArray(value)) {
    for (const [key, child] of Object.entries(value)) flatten(child, prefix ? `${prefix}.${key}` : key, out);
  } else {
    out[prefix] = value;
  }
  return out;
}

const shown = (value) => (value === undefined ? "–" : JSON.stringify(value));

// runs: [{id, group, config}]. Returns {fields, same} where fields is [[field, [value per run]]]
// for every field whose values are not all equal (sorted by name), and same counts the rest.
export function configDiff(runs) {
  const flat = runs.map((run) => flatten(run.config || {}, "", {}));
  const keys = [...new Set(flat.flatMap((f) => Object.keys(f)))].sort();
  const fields = [];
  let same = 0;
  for (const key of keys) {
    const values = flat.map((f) => shown(f[key]));
    if (values.every((v) => v === values[0])) same += 1;
    else fields.push([key, values]);
  }
  return { fields, same };
}
