"""Renders a Fig. 9-like view of a myocem muscle run: the transmembrane
potential Vm on the fibers, over the deformed body coloured by the active
stress gamma, at one output time, with the outline of the body before the
stimulus (after the prestretch) for the deformation. Headless, with
ParaView's pvbatch:

    pvbatch scripts/render_fig9.py RUN_DIR [--time MS] [--output PNG]
                                           [--size WIDTH HEIGHT]

gamma is coloured from 0 to its largest value over the whole series (a
twitch reaches about 0.1, a tetanus about 1), so that the same colour means
the same gamma in every image of a run. The deformation is drawn at true
scale, as the fibers are (their points are the deformed positions).

RUN_DIR is the output directory of a `muscle` study written with
`Output/Output interval` > 0 (it holds body.pvd and fibers.pvd). Without
--time the last output time is taken; without --output the image is
RUN_DIR/fig9_<time>ms.png. On a machine without a display, run it under
xvfb-run (Debian's ParaView renders through X).
"""
import argparse
import os
import sys

from paraview import simple as pv


def parse_arguments(argv):
    parser = argparse.ArgumentParser(prog="render_fig9.py", description=__doc__.split("\n\n")[0])
    parser.add_argument("run_dir", help="output directory of a muscle study (body.pvd, fibers.pvd)")
    parser.add_argument("--time", type=float, default=None, help="output time, ms (default: the last)")
    parser.add_argument("--output", default=None, help="PNG file to write")
    parser.add_argument("--size", type=int, nargs=2, default=[1600, 700], metavar=("WIDTH", "HEIGHT"))
    return parser.parse_args(argv)


def fail(message):
    sys.stderr.write("render_fig9.py: error: " + message + "\n")
    sys.exit(2)


def show_scalar_bar(lut, view, display, title, x):
    """A horizontal scalar bar in black along the bottom, starting at x."""
    bar = pv.GetScalarBar(lut, view)
    bar.Title = title
    bar.ComponentTitle = ""
    bar.TitleColor = bar.LabelColor = [0, 0, 0]
    bar.WindowLocation = "Any Location"
    bar.Position = [x, 0.05]
    bar.Orientation = "Horizontal"
    bar.ScalarBarLength = 0.33
    display.SetScalarBarVisibility(view, True)


def series_range(source, times, array):
    """The range of a cell array over every time of a series."""
    low, high = float("inf"), float("-inf")
    for t in times:
        source.UpdatePipeline(t)
        a, b = source.CellData[array].GetRange()
        low, high = min(low, a), max(high, b)
    return low, high


def main(argv):
    args = parse_arguments(argv)
    body_file = os.path.join(args.run_dir, "body.pvd")
    fibers_file = os.path.join(args.run_dir, "fibers.pvd")
    for f in (body_file, fibers_file):
        if not os.path.isfile(f):
            fail(f + " does not exist; was the study run with `Output/Output interval` > 0?")

    body = pv.PVDReader(FileName=body_file)
    fibers = pv.PVDReader(FileName=fibers_file)
    times = list(body.TimestepValues) if body.TimestepValues else [0.0]
    time = times[-1] if args.time is None else args.time
    if time < times[0] - 1e-9 or time > times[-1] + 1e-9:
        fail("time %g ms is outside the output times %g..%g ms" % (time, times[0], times[-1]))
    # The nearest output time: the series holds snapshots, not a continuum.
    time = min(times, key=lambda t: abs(t - time))

    view = pv.CreateRenderView()
    view.ViewSize = args.size
    view.Background = [1, 1, 1]
    view.OrientationAxesVisibility = 0
    view.ViewTime = time
    try:  # ParaView >= 5.10 keeps the background in a palette unless told otherwise
        view.UseColorPaletteForBackground = 0
    except AttributeError:
        pass

    # The body: the reference mesh warped by its displacement u (cm), half
    # transparent so that the fibers inside show.
    warped = pv.WarpByVector(Input=body, Vectors=["POINTS", "u"], ScaleFactor=1.0)
    # The cells come with points of their own: merge them, so that only the
    # outer surface is drawn (the inner element faces would veil the fibers).
    surface = pv.ExtractSurface(Input=pv.CleantoGrid(Input=warped))
    body_display = pv.Show(surface, view)
    pv.ColorBy(body_display, ("CELLS", "gamma"))
    gamma_lut = pv.GetColorTransferFunction("gamma")
    gamma_lut.ApplyPreset("Grayscale", True)
    gamma_lut.InvertTransferFunction()
    low, high = series_range(body, times, "gamma")
    top = high if high > 0 else 1.0
    gamma_lut.RescaleTransferFunction(min(0.0, low), top)
    gamma_lut.AutomaticRescaleRangeMode = "Never"
    body_display.Opacity = 0.3
    show_scalar_bar(gamma_lut, view, body_display, "gamma (series max %.3g)" % top, 0.12)
    print("render_fig9.py: gamma coloured from %.6g to %.6g (its range over the series)" % (min(0.0, low), top))
    outline = pv.Show(pv.FeatureEdges(Input=surface), view)
    outline.DiffuseColor = outline.AmbientColor = [0.2, 0.2, 0.2]
    outline.ColorArrayName = [None, ""]
    # The body before the stimulus, thin and grey: the contraction is the
    # difference between the two outlines.
    # The series held at its first output time (ForceTime): the prestretched
    # body before the stimulus.
    start = pv.ForceTime(Input=body)
    start.ForcedTime = times[0]
    start.IgnorePipelineTime = 1
    before = pv.WarpByVector(Input=start, Vectors=["POINTS", "u"], ScaleFactor=1.0)
    reference = pv.Show(pv.FeatureEdges(Input=pv.ExtractSurface(Input=pv.CleantoGrid(Input=before))), view)
    reference.DiffuseColor = reference.AmbientColor = [0.6, 0.6, 0.6]
    reference.ColorArrayName = [None, ""]
    reference.LineWidth = 1.0
    outline.LineWidth = 2.0

    # The fibers (their points are already on the deformed geometry; the tube
    # filter takes polygonal data, hence the surface), Vm in mV
    # on the range of a skeletal-muscle action potential.
    tubes = pv.Tube(Input=pv.ExtractSurface(Input=fibers), Radius=0.03, NumberofSides=8)
    fiber_display = pv.Show(tubes, view)
    pv.ColorBy(fiber_display, ("POINTS", "Vm_mV"))
    vm_lut = pv.GetColorTransferFunction("Vm_mV")
    vm_lut.ApplyPreset("Jet", True)
    vm_lut.RescaleTransferFunction(-90.0, 40.0)
    vm_lut.AutomaticRescaleRangeMode = "Never"
    show_scalar_bar(vm_lut, view, fiber_display, "Vm (mV)", 0.56)

    text = pv.Text(Text="t = %g ms\ngrey: the body at t = %g ms" % (time, times[0]))
    text_display = pv.Show(text, view)
    text_display.Color = [0, 0, 0]
    text_display.WindowLocation = "Upper Left Corner"

    view.CameraPosition = [-4.0, -9.0, 7.0]
    view.CameraViewUp = [0, 0, 1]
    view.ResetCamera()
    pv.Render(view)
    # ResetCamera leaves room for any orientation: closer, for a long body.
    view.GetActiveCamera().Zoom(1.5)
    pv.Render(view)

    output = args.output or os.path.join(args.run_dir, "fig9_%gms.png" % time)
    pv.SaveScreenshot(output, view, ImageResolution=args.size)
    print("render_fig9.py: wrote %s (t = %g ms)" % (output, time))


if __name__ == "__main__":
    main(sys.argv[1:])
