// A small scrolling line chart on a canvas: the last `capacity` values of a few series.
"use strict";

class LineChart {
  constructor(canvas, { title, unit, series, capacity = 300 }) {
    this.canvas = canvas;
    this.context = canvas.getContext("2d");
    this.title = title;
    this.unit = unit;
    this.series = series.map((s) => ({ ...s, values: [] }));
    this.capacity = capacity;
    this.dirty = true;
    // The canvas is as wide as the panel gives it (CSS), its height the markup's; the pixels
    // follow both and the screen's density, so a narrow panel never cuts the chart off.
    this.cssHeight = canvas.height;
    canvas.style.height = `${this.cssHeight}px`;
    window.addEventListener("resize", () => (this.dirty = true));
    this.layout = { titleRight: 0, legendLeft: 0, legendRow: 0 };  // for the page's tests
  }

  push(seriesIndex, value) {
    if (!Number.isFinite(value)) return;
    const values = this.series[seriesIndex].values;
    values.push(value);
    if (values.length > this.capacity) values.shift();
    this.dirty = true;
  }

  draw() {
    if (!this.dirty) return;
    this.dirty = false;
    const { context: g, canvas } = this;
    const width = canvas.clientWidth || canvas.width, height = this.cssHeight;
    const density = window.devicePixelRatio || 1;
    if (canvas.width !== Math.round(width * density)) {
      canvas.width = Math.round(width * density);
      canvas.height = Math.round(height * density);
    }
    g.setTransform(density, 0, 0, density, 0, 0);
    g.clearRect(0, 0, width, height);
    const left = 40, right = 8, bottom = 14;
    g.font = "11px sans-serif";
    // The legend goes right of the title when it fits there, else on a row of its own.
    const legends = this.series.map((s) => {
      const last = s.values.length ? s.values[s.values.length - 1] : NaN;
      const text = `${s.name} ${Number.isFinite(last) ? last.toFixed(1) : "-"}`;
      return { s, text, width: g.measureText(text).width + 14 };
    });
    const titleRight = left + g.measureText(this.title).width + 8;
    const legendWidth = legends.reduce((sum, l) => sum + l.width, 0);
    const legendRow = width - right - legendWidth >= titleRight ? 0 : 1;
    const top = 20 + 14 * legendRow;
    const all = this.series.flatMap((s) => s.values);
    // The scale starts at zero and ends a little above the largest value shown.
    const max = Math.max(1e-9, ...all) * 1.15;
    g.fillStyle = "#8c96a3";
    g.fillText(this.title, left, 13);
    g.strokeStyle = "#2c333d";
    g.lineWidth = 1;
    for (let i = 0; i <= 4; ++i) {
      const y = top + ((height - top - bottom) * i) / 4;
      g.beginPath();
      g.moveTo(left, y);
      g.lineTo(width - right, y);
      g.stroke();
      g.fillText(((max * (4 - i)) / 4).toFixed(max < 10 ? 1 : 0), 4, y + 4);
    }
    g.fillText(this.unit, 4, height - 2);
    let legendX = width - right;
    const legendY = 14 + 14 * legendRow;
    for (const { s, text, width: w } of [...legends].reverse()) {
      legendX -= w;
      g.fillStyle = s.color;
      g.fillRect(legendX, legendY - 8, 8, 8);
      g.fillText(text, legendX + 11, legendY);
    }
    this.layout = { titleRight, legendLeft: legendX, legendRow, width };
    for (const s of this.series) {
      if (s.values.length < 2) continue;
      g.strokeStyle = s.color;
      g.lineWidth = 1.5;
      g.beginPath();
      s.values.forEach((v, i) => {
        const x = left + ((width - left - right) * i) / (this.capacity - 1);
        const y = height - bottom - ((height - top - bottom) * v) / max;
        if (i === 0) g.moveTo(x, y);
        else g.lineTo(x, y);
      });
      g.stroke();
    }
  }
}
