// The point set being edited, with undo and redo.

export class PointStore {
  constructor() {
    this.points = [];
    this.undoStack = [];
    this.redoStack = [];
    this.selected = -1;
    this.listeners = [];
  }

  /** Call fn(reason) after every change. */
  onChange(fn) { this.listeners.push(fn); }

  notify(reason) { for (const fn of this.listeners) fn(reason); }

  snapshot() {
    this.undoStack.push(this.points.map((p) => [p[0], p[1]]));
    if (this.undoStack.length > 500) this.undoStack.shift();
    this.redoStack = [];
  }

  /** Replace every point (one undo step). */
  set(points, reason = "set") {
    this.snapshot();
    this.points = points.map((p) => [p[0], p[1]]);
    this.selected = -1;
    this.notify(reason);
  }

  add(x, y) {
    this.snapshot();
    this.points.push([x, y]);
    this.selected = this.points.length - 1;
    this.notify("add");
  }

  /** Start moving point i: the move is one undo step however long the drag. */
  beginMove(i) { this.snapshot(); this.selected = i; }

  move(i, x, y) {
    this.points[i] = [x, y];
    this.notify("drag");
  }

  remove(i) {
    if (i < 0 || i >= this.points.length) return false;
    this.snapshot();
    this.points.splice(i, 1);
    this.selected = -1;
    this.notify("delete");
    return true;
  }

  clear() {
    if (!this.points.length) return;
    this.set([], "clear");
  }

  undo() {
    if (!this.undoStack.length) return false;
    this.redoStack.push(this.points);
    this.points = this.undoStack.pop();
    this.selected = -1;
    this.notify("undo");
    return true;
  }

  redo() {
    if (!this.redoStack.length) return false;
    this.undoStack.push(this.points);
    this.points = this.redoStack.pop();
    this.selected = -1;
    this.notify("redo");
    return true;
  }
}
