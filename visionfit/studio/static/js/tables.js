// Plain data tables of text cells: the experiments' tables and a detection's cross-check.

export function dataTable(className, columns, rows) {
  const table = document.createElement("table");
  table.className = `data-table ${className}`;
  const head = table.createTHead().insertRow();
  for (const title of columns) {
    const th = document.createElement("th");
    th.textContent = title;
    head.appendChild(th);
  }
  const body = table.createTBody();
  for (const row of rows) {
    const tr = body.insertRow();
    for (const text of row) tr.insertCell().textContent = text;
  }
  return table;
}
