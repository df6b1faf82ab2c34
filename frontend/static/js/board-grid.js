// The board's grid: cell numbering and neighbours, shared by the drawing, the game page and
// the admin replay. Cells are integers r * cols + c, row 0 at the top; every cell is CELL
// (100) user units square in the board's SVG.

export const CELL = 100;

export const DIRECTIONS = Object.freeze(["up", "right", "down", "left"]);
const DELTA = { up: [-1, 0], right: [0, 1], down: [1, 0], left: [0, -1] };

export function toSet(cells) {
  return new Set(Array.isArray(cells) ? cells : []);
}

export function rowCol(board, cell) {
  return [Math.floor(cell / board.cols), cell % board.cols];
}

/** The cell next to `cell` in `direction`, or -1 when that leaves the map. */
export function neighbour(board, cell, direction) {
  const d = DELTA[direction];
  if (!d || cell < 0) return -1;
  const [r, c] = rowCol(board, cell);
  const nr = r + d[0];
  const nc = c + d[1];
  if (nr < 0 || nc < 0 || nr >= board.rows || nc >= board.cols) return -1;
  return nr * board.cols + nc;
}

/** The top-left corner of `cell` in the board's SVG coordinates. */
export function origin(board, cell) {
  const [r, c] = rowCol(board, cell);
  return [c * CELL, r * CELL];
}
