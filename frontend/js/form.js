// A form generated from a JSON schema (the engine's RunConfig, GET /schema/config), so the form
// never drifts from the engine: every field, bound, choice and description comes from it.
// Every input carries data-field="<prefix>.<path>", the name the API's 4xx bodies use.
import { h } from "./dom.js";

function resolve(schema, root) {
  if (schema && schema.$ref) {
    const name = schema.$ref.split("/").pop();
    return { ...root.$defs[name], ...Object.fromEntries(Object.entries(schema).filter(([k]) => k !== "$ref")) };
  }
  return schema;
}

// The non-null branch of Optional[...] (anyOf [X, null]), and whether null is allowed.
function unwrap(schema) {
  if (!schema.anyOf) return { inner: schema, nullable: false };
  const branches = schema.anyOf.filter((b) => b.type !== "null");
  const nullable = branches.length < schema.anyOf.length;
  if (branches.length === 1) return { inner: { ...schema, ...branches[0], anyOf: undefined }, nullable };
  return { inner: { ...schema, type: "json" }, nullable };
}

function label(name, schema) {
  return schema.title || name.replace(/_/g, " ");
}

function bounds(schema) {
  const out = {};
  if (schema.minimum !== undefined) out.min = schema.minimum;
  if (schema.maximum !== undefined) out.max = schema.maximum;
  return out;
}

// One field: returns {row, read(), write(value)}.
function field(path, name, rawSchema, root, choices) {
  const { inner: schema, nullable } = unwrap(resolve(rawSchema, root));
  const id = `f-${path.replace(/\./g, "-")}`;
  const help = schema.description || "";
  let input;
  let read;
  let write;
  if (schema.enum) {
    // Optional[Literal]: a first option reads as null, labelled as the schema says unset means.
    const unset = nullable ? [h("option", { value: "" }, schema.unset || "none")] : [];
    input = h("select", { id }, unset, schema.enum.map((v) => h("option", { value: v }, v)));
    read = () => (nullable && input.value === "" ? null : input.value);
    write = (v) => { input.value = v ?? schema.default ?? ""; };
  } else if (schema.type === "boolean") {
    input = h("input", { id, type: "checkbox" });
    read = () => input.checked;
    write = (v) => { input.checked = Boolean(v); };
  } else if (schema.type === "integer" || schema.type === "number") {
    input = h("input", { id, type: "number", step: schema.type === "integer" ? 1 : "any", ...bounds(schema),
      placeholder: nullable ? (schema.unset || "none") : "" });
    // "6e" is no number: the browser shows it but reports "" (badInput). It is sent as typed
    // text, so that the API refuses it at its field instead of the preset's value going in;
    // an empty field is sent as null for the same reason ("a value is required here").
    read = () => (input.validity.badInput ? "not a number"
      : input.value === "" ? null : Number(input.value));
    write = (v) => { input.value = v ?? ""; };
  } else if (schema.type === "array") {
    input = h("input", { id, type: "text", placeholder: nullable ? "none" : "comma-separated, e.g. 64, 64" });
    read = () => (input.value.trim() === "" ? (nullable ? null : []) : input.value.split(",").map((s) => {
      const t = s.trim();
      return t !== "" && !Number.isNaN(Number(t)) ? Number(t) : t;
    }));
    write = (v) => { input.value = (v || []).join(", "); };
  } else if (schema.type === "object" || schema.type === "json") {
    input = h("textarea", { id, rows: 2, placeholder: "{}" });
    read = () => {
      const text = input.value.trim();
      if (!text) return nullable ? null : {};
      try { return JSON.parse(text); } catch { return text; } // the API names the field
    };
    write = (v) => { input.value = v === null || v === undefined ? "" : JSON.stringify(v); };
  } else {
    input = h("input", { id, type: "text", list: choices ? `${id}-choices` : undefined,
      placeholder: nullable ? "none" : "" });
    read = () => (input.value === "" && nullable ? null : input.value);
    write = (v) => { input.value = v ?? ""; };
  }
  input.dataset.field = path;
  input.name = path;
  const row = h("div", { class: "field", dataset: { field: path } },
    h("label", { for: id }, label(name, schema)), input,
    choices ? h("datalist", { id: `${id}-choices` }, choices.map((c) => h("option", { value: c }))) : null,
    h("small", { class: "help" }, help),
    h("small", { class: "field-error", role: "alert" }));
  write(schema.default);
  return { row, read, write, reset: () => write(schema.default) };
}

// The whole form for an object schema. `choices` maps a path to suggested values (env ids).
export function schemaForm(root, { prefix = "config", choices = {} } = {}) {
  const fields = new Map(); // path -> field
  function build(schema, path) {
    const resolved = resolve(schema, root);
    const rows = [];
    for (const [name, child] of Object.entries(resolved.properties || {})) {
      const childPath = `${path}.${name}`;
      const target = resolve(child, root);
      if (target.type === "object" && target.properties) {
        rows.push(h("fieldset", { dataset: { field: childPath } },
          h("legend", {}, name), h("small", { class: "help" }, child.description || ""),
          build(target, childPath)));
      } else {
        const f = field(childPath, name, child, root, choices[childPath]);
        fields.set(childPath, f);
        rows.push(f.row);
      }
    }
    return rows;
  }
  const element = h("div", { class: "schema-form" }, build(root, prefix));

  function read() {
    const out = {};
    for (const [path, f] of fields) {
      const value = f.read();
      if (value === undefined) continue;
      const keys = path.split(".").slice(1);
      let node = out;
      keys.slice(0, -1).forEach((k) => { node = node[k] ??= {}; });
      node[keys[keys.length - 1]] = value;
    }
    return out;
  }

  function write(values, path = prefix) {
    for (const [key, value] of Object.entries(values || {})) {
      const childPath = `${path}.${key}`;
      if (fields.has(childPath)) fields.get(childPath).write(value);
      else if (value && typeof value === "object" && !Array.isArray(value)) write(value, childPath);
    }
  }

  // Every field back to the schema's default: the form as it is before any preset.
  function reset() {
    for (const f of fields.values()) f.reset();
  }

  return { element, read, write, reset, fields };
}

// Show the API's 4xx detail next to the fields it names ("config.policy.hidden_sizes.0" goes
// to the closest field, "config.policy.hidden_sizes"); what matches no field is returned.
export function showErrors(container, detail) {
  container.querySelectorAll(".field-error").forEach((el) => { el.textContent = ""; });
  container.querySelectorAll(".invalid").forEach((el) => el.classList.remove("invalid"));
  const unplaced = [];
  for (const error of detail) {
    let path = error.field || "";
    let row = null;
    while (path && !row) {
      row = container.querySelector(`.field[data-field="${CSS.escape(path)}"]`);
      if (!row) path = path.includes(".") ? path.slice(0, path.lastIndexOf(".")) : "";
    }
    if (row) {
      row.classList.add("invalid");
      const box = row.querySelector(".field-error");
      box.textContent = (box.textContent ? box.textContent + "; " : "") + error.message;
    } else {
      unplaced.push(error);
    }
  }
  return unplaced;
}
