// Keeps a 2D canvas's backing store at its CSS size times the device pixel
// ratio (sharp on a tablet's high-density screen) and calls back on a change.
export function trackCanvasSize(canvas, onResize) {
  const apply = () => {
    const ratio = window.devicePixelRatio || 1;
    const width = Math.max(1, Math.round(canvas.clientWidth * ratio));
    const height = Math.max(1, Math.round(canvas.clientHeight * ratio));
    if (canvas.width === width && canvas.height === height) return;
    canvas.width = width;
    canvas.height = height;
    onResize();
  };
  new ResizeObserver(apply).observe(canvas);
  apply();
}
