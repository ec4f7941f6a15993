set terminal pngcairo size 900,560 noenhanced
set grid
set key outside right
set datafile missing 'NaN'
set logscale x 2
set xlabel 'instances'
set output 'plots/fig16_frame_time_rt_animated.png'
set ylabel 'frame time (ms)'
set title "Frame time vs instances (rt, animated)"
plot 'plots/frames_rt_animated.dat' using 1:2 with linespoints lw 2 title 'Triangle-only', 'plots/frames_rt_animated.dat' using 1:5 with linespoints lw 2 title 'SDF-only 256^3', 'plots/frames_rt_animated.dat' using 1:8 with linespoints lw 2 title 'Hybrid-A', 'plots/frames_rt_animated.dat' using 1:14 with linespoints lw 2 title 'Hybrid-B'
set output 'plots/fig17_fps_rt_animated.png'
set ylabel 'FPS'
set title "FPS vs instances (rt, animated)"
plot 'plots/frames_rt_animated.dat' using 1:3 with linespoints lw 2 title 'Triangle-only', 'plots/frames_rt_animated.dat' using 1:6 with linespoints lw 2 title 'SDF-only 256^3', 'plots/frames_rt_animated.dat' using 1:9 with linespoints lw 2 title 'Hybrid-A', 'plots/frames_rt_animated.dat' using 1:15 with linespoints lw 2 title 'Hybrid-B'
set output 'plots/fig18_improvement_rt_animated.png'
set ylabel '% frame time below SDF-only'
set title "Improvement over SDF-only (rt, animated)"
plot 'plots/frames_rt_animated.dat' using 1:4 with linespoints lw 2 title 'Triangle-only', 'plots/frames_rt_animated.dat' using 1:10 with linespoints lw 2 title 'Hybrid-A', 'plots/frames_rt_animated.dat' using 1:16 with linespoints lw 2 title 'Hybrid-B', 'plots/frames_rt_animated.dat' using 1:23 with linespoints dt 2 lw 2 title 'thesis Hybrid-A', 'plots/frames_rt_animated.dat' using 1:24 with linespoints dt 2 lw 2 title 'thesis Hybrid-B'
set output 'plots/fig19_memory_total_rt.png'
set logscale y 10
set ylabel 'KB (thesis categories)'
set title "Total memory (rt)"
plot 'plots/memory_rt.dat' using 1:2 with linespoints lw 2 title 'Triangle-only', 'plots/memory_rt.dat' using 1:3 with linespoints lw 2 title 'SDF-only 256^3', 'plots/memory_rt.dat' using 1:4 with linespoints lw 2 title 'Hybrid-A', 'plots/memory_rt.dat' using 1:6 with linespoints lw 2 title 'Hybrid-B', 'plots/memory_rt.dat' using 1:9 with linespoints dt 2 title 'thesis SDF-only', 'plots/memory_rt.dat' using 1:10 with linespoints dt 2 title 'thesis Hybrid-A', 'plots/memory_rt.dat' using 1:11 with linespoints dt 2 title 'thesis Hybrid-B'
unset logscale y
set output 'plots/fig20_memory_total_hybrids_rt.png'
set ylabel 'KB (thesis categories)'
set title "Total memory, hybrid pipelines (rt)"
plot 'plots/memory_rt.dat' using 1:4 with linespoints lw 2 title 'Hybrid-A', 'plots/memory_rt.dat' using 1:6 with linespoints lw 2 title 'Hybrid-B', 'plots/memory_rt.dat' using 1:10 with linespoints dt 2 title 'thesis Hybrid-A', 'plots/memory_rt.dat' using 1:11 with linespoints dt 2 title 'thesis Hybrid-B'
set output 'plots/fig21_memory_breakdown_rt.png'
unset logscale x
set logscale y 10
set yrange [0.1:*]
set style data histograms
set style histogram clustered
set style fill solid 0.8
set xlabel 'category'
set ylabel 'KB'
set xtics rotate by -20
set title "Memory by category at 1024 instances (rt)"
plot 'plots/memory_breakdown_rt.dat' using 2:xtic(1) title columnheader, 'plots/memory_breakdown_rt.dat' using 3 title columnheader, 'plots/memory_breakdown_rt.dat' using 4 title columnheader, 'plots/memory_breakdown_rt.dat' using 5 title columnheader
set output 'plots/fig22_memory_breakdown_hybrids_rt.png'
set title "Memory by category at 1024 instances, hybrid pipelines (rt)"
plot 'plots/memory_breakdown_rt.dat' using 4:xtic(1) title columnheader, 'plots/memory_breakdown_rt.dat' using 5 title columnheader
unset logscale y
set yrange [*:*]
unset style
set xtics norotate
set xlabel 'instances'
set logscale x 2
