# Draws line_source_convergence.png from the table of doc/emg.md (gnuplot line_source_convergence.gp).
set terminal pngcairo size 700,450 font 'sans,11'
set output 'line_source_convergence.png'
set logscale xy
set xlabel 'cell size at the fiber (mm), refined uniformly'
set ylabel 'largest error at 5-20 mm (%)'
set grid
set xrange [0.4:2.5]
set key top left
set title 'one fiber in a volume conductor against the analytic line source' noenhanced
plot 'line_source_convergence.dat' using 1:3 with linespoints lw 2 pt 7 title 'isotropic, sigma = 5 mS/cm', \
     'line_source_convergence.dat' using 1:5 with linespoints lw 2 pt 5 title 'anisotropic, 5 / 1 mS/cm', \
     5 with lines dt 2 lc rgb 'gray' title 'test limit at level 1 (5 %)'
