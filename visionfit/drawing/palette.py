"""The colours of annotated images, figures and comparison legends."""

#: RGB colours, chosen to stay distinguishable on photographs; enough for every method and
#: the four cross-check peers of a comparison without repeats.
PALETTE = [(255, 200, 0), (0, 120, 255), (60, 220, 60), (230, 60, 230), (255, 40, 40),
           (0, 255, 255), (255, 140, 0), (255, 105, 180), (120, 0, 255), (180, 255, 120),
           (255, 255, 255), (0, 170, 140), (160, 82, 45), (150, 150, 150)]

#: One colour per method, the same in every figure.
METHOD_COLORS = {
    "paton": "#1f77b4", "rosin": "#ff7f0e", "gander": "#2ca02c",
    "bookstein": "#d62728", "fitzgibbon": "#9467bd", "geometric": "#8c564b",
    "taubin": "#393b79", "hyper": "#637939", "sampson": "#8c6d31", "jeffreys": "#843c39",
}
REFERENCE_COLOR = "#222222"
#: Colours of the cross-check peers in figures.
PEER_COLORS = {"cv2.fitEllipse": "#e377c2", "cv2.fitEllipseDirect": "#17becf", "cv2.fitEllipseAMS": "#bcbd22",
               "skimage.EllipseModel": "#7f7f7f"}
#: Colours of curves with no method colour, in order.
FIGURE_PALETTE = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#17becf")
