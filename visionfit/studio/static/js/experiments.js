// The experiments panel: run one of the study's experiments, show its findings, tables and figures.

import * as api from "./api.js";
import { num } from "./fits.js";
import { dataTable } from "./tables.js";

const $ = (id) => document.getElementById(id);

function cell(value) {
  return typeof value === "number" ? num(value) : value === null || value === undefined ? "—" : String(value);
}

function tableOf(table) {
  return dataTable("experiment-table", table.columns, table.rows.map((row) => row.map(cell)));
}

function element(tag, text, className) {
  const node = document.createElement(tag);
  node.textContent = text;
  if (className) node.className = className;
  return node;
}

function showRun(response) {
  const out = $("experiment-output");
  out.replaceChildren();
  for (const experiment of response.experiments) {
    out.appendChild(element("h3", experiment.title));
    out.appendChild(element("p", experiment.setup));
    for (const finding of experiment.findings) out.appendChild(element("p", finding, "finding"));
    for (const table of experiment.tables) {
      out.appendChild(element("h4", table.title));
      out.appendChild(tableOf(table));
    }
    for (const figure of experiment.figures) {
      const img = document.createElement("img");
      img.src = api.withToken(`/api/experiments/${response.run}/${figure}`);
      img.alt = figure;
      out.appendChild(img);
    }
  }
}

export function setupExperiments(session, setStatus, attempt) {
  const select = $("exp-name");
  for (const name of session.experiments) {
    const option = document.createElement("option");
    option.value = name;
    option.textContent = name;
    select.appendChild(option);
  }
  $("run-experiment").addEventListener("click", () => attempt(async () => {
    const body = { name: select.value, seed: $("exp-seed").valueAsNumber || 0, trials: $("exp-trials").valueAsNumber || 10 };
    setStatus(`running the ${body.name} experiment…`);
    $("run-experiment").disabled = true;
    try {
      const response = await api.post("/api/experiments", body);
      showRun(response);
      setStatus(`${body.name}: ${response.experiments.length} experiment(s) done`);
    } finally {
      $("run-experiment").disabled = false;
    }
  }));
}
